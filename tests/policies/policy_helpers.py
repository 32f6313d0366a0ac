"""Helpers for the policy tests (not a test module): hand-made world snapshots and starts."""

from __future__ import annotations

import numpy as np

from vistrack.envs.state import TrackingMap, WorldState
from vistrack.envs.visibility import line_of_sight
from vistrack.policies.map_corners import MapCorners, edge_clearance, inside_obstacle


def state(tmap: TrackingMap, p, e, *, dt: float = 0.1, v_e: float = 0.8, radius: float = 0.1) -> WorldState:
    return WorldState(map=tmap, time=0.0, dt=dt,
                      positions={"pursuer_0": np.asarray(p, float), "evader_0": np.asarray(e, float)},
                      velocities={"pursuer_0": np.zeros(2), "evader_0": np.zeros(2)},
                      max_speeds={"pursuer_0": 1.0, "evader_0": v_e}, radius=radius,
                      visible={"pursuer_0": True})


def free_visible_pairs(tmap: TrackingMap, n: int, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(seed)
    mc = MapCorners.of(tmap)
    box = tmap.bounds or (-10.0, -10.0, 10.0, 10.0)
    out = []
    while len(out) < n:
        pts = rng.uniform(box[:2], box[2:], size=(2, 2))
        if inside_obstacle(pts, mc).any() or (edge_clearance(pts, mc) < 0.2).any():
            continue
        if line_of_sight(pts[0], pts[1], tmap):
            out.append((pts[0], pts[1]))
    return out
