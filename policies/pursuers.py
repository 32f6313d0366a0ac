"""Scripted pursuers: keep-distance and LaValle et al.'s one-step "maximise the minimum escape time".

World frame and units as in `vistrack.envs.state`. The greedy and random pursuers live in
`vistrack.policies.scripted`, the analytic ones in `corner_pursuer` and `fields`.

* `KeepDistancePursuer` ("keep-distance"): holds a preferred distance to the evader along
  the line of sight: towards it when farther, away when nearer, at a speed proportional to
  the error (full speed when the error exceeds one step's travel).
* `MaxMinEscapePursuer` ("max-min-escape"): the one-step heuristic of LaValle, Gonzalez-Banos,
  Becker and Latombe (1997, "Motion strategies for maintaining visibility of a moving
  target"). Candidate moves are `n_headings` full-speed steps plus standing still; a
  candidate p' is dropped if it ends inside an obstacle, closer than the agent radius to one,
  or outside the bounds. Its escape time is 0 if p' does not see the evader, else the least
  time v_e^-1 * dist(e, ray) for the evader to reach a shadow ray of p': the ray from each
  convex vertex v seen from p' along v - p', for the vertices where the line p'v is tangent
  to v's polygon (both neighbours of v on one side of it); inf with no such vertex. The
  pursuer takes the candidate with the largest escape time; ties (within 1e-9 s, e.g. all
  inf) go to the candidate nearest the evader.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vistrack.envs.state import WorldState
from vistrack.policies.base import heading_to_action
from vistrack.policies.map_corners import (
    MapCorners,
    cross2,
    edge_clearance,
    inside_obstacle,
    segments_clear,
    vertices_visible,
)


def _nearest_evader(state: WorldState, me: np.ndarray) -> tuple[np.ndarray, float]:
    a = min(state.evaders, key=lambda x: float(np.hypot(*(state.positions[x] - me))))
    return np.asarray(state.positions[a], dtype=np.float64), float(state.max_speeds[a])


@dataclass
class KeepDistancePursuer:
    """Keeps `distance` metres from the evader along the line of sight."""

    agent: str
    distance: float = 2.0

    def __post_init__(self) -> None:
        if not np.isfinite(self.distance) or self.distance < 0:
            raise ValueError(f"distance must be a finite number >= 0, got {self.distance!r}")

    def reset(self, seed: int | None = None) -> None:
        return None

    def act(self, obs: np.ndarray, state: WorldState) -> np.ndarray:
        p = np.asarray(state.positions[self.agent], dtype=np.float64)
        e, _ = _nearest_evader(state, p)
        d = e - p
        gap = float(np.hypot(*d)) - self.distance
        step = float(state.max_speeds[self.agent]) * float(state.dt)
        frac = min(1.0, abs(gap) / step) if step > 0 else 1.0
        return heading_to_action(np.sign(gap) * d, frac)


def shadow_escape_times(candidates: np.ndarray, e: np.ndarray, v_e: float, mc: MapCorners) -> np.ndarray:
    """(C, 2) pursuer positions -> (C,) evader's least time to a shadow ray (0 if e unseen).

    On indexed maps the compiled form (`MapIndex.shadow_distances`: the same arithmetic, the sight
    of a vertex tested only for tangent vertices, nearest first)."""
    c = np.asarray(candidates, dtype=np.float64).reshape(-1, 2)
    e = np.asarray(e, dtype=np.float64).reshape(2)
    if mc.indexed and len(mc.vertices):
        return mc.index.shadow_distances(c, e) / v_e
    out = np.full(len(c), np.inf)
    if len(mc.vertices):
        seen = vertices_visible(c, mc)  # (C, M)
        ray = mc.vertices[None] - c[:, None]  # direction p' -> v, continued beyond v
        side_prev = cross2(ray, (mc.prev - mc.vertices)[None])
        side_next = cross2(ray, (mc.next - mc.vertices)[None])
        occluding = seen & (side_prev * side_next >= 0)
        rx, ry = ray[..., 0], ray[..., 1]  # plain products and sums, as the compiled form computes them
        n2 = np.maximum(rx * rx + ry * ry, 1e-300)
        rel = e - mc.vertices
        s = np.maximum((rx * rel[:, 0] + ry * rel[:, 1]) / n2, 0.0)
        dist = np.hypot(e[0] - (mc.vertices[:, 0] + s * rx), e[1] - (mc.vertices[:, 1] + s * ry))
        out = np.where(occluding, dist / v_e, np.inf).min(axis=1)
    sees_e = segments_clear(c, np.broadcast_to(e, c.shape), mc)
    return np.where(sees_e, out, 0.0)


@dataclass
class MaxMinEscapePursuer:
    """LaValle et al.'s one-step max-min escape-time pursuer (see the module docstring)."""

    agent: str
    n_headings: int = 16

    def __post_init__(self) -> None:
        if self.n_headings < 1:
            raise ValueError(f"n_headings must be >= 1, got {self.n_headings}")
        ang = np.linspace(0.0, 2 * np.pi, self.n_headings, endpoint=False)
        self._dirs = np.vstack([np.zeros((1, 2)), np.column_stack([np.cos(ang), np.sin(ang)])])

    def reset(self, seed: int | None = None) -> None:
        return None

    def act(self, obs: np.ndarray, state: WorldState) -> np.ndarray:
        p = np.asarray(state.positions[self.agent], dtype=np.float64)
        e, v_e = _nearest_evader(state, p)
        mc = MapCorners.of(state.map)
        cand = p + float(state.max_speeds[self.agent]) * float(state.dt) * self._dirs
        ok = ~inside_obstacle(cand, mc) & (edge_clearance(cand, mc) >= float(state.radius))
        if state.map.bounds is not None:
            x0, y0, x1, y1 = state.map.bounds
            r = float(state.radius)
            ok &= ((cand[:, 0] >= x0 + r) & (cand[:, 0] <= x1 - r)
                   & (cand[:, 1] >= y0 + r) & (cand[:, 1] <= y1 - r))
        ok[0] = True  # standing still is always possible
        esc = np.where(ok, shadow_escape_times(cand, e, v_e, mc), -np.inf)
        best = esc.max()
        close = np.where(np.isclose(esc, best, rtol=0.0, atol=1e-9) | ((esc == best) & np.isinf(best)),
                         np.hypot(*(cand - e).T), np.inf)
        k = int(np.argmin(close))
        return heading_to_action(self._dirs[k])
