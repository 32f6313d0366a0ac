"""Map preparation for the analytic policies: what their decisions build once per map and process,
done ahead of the first decision.

World frame and units as in `vistrack.envs.state`. A privileged policy's first decision on a map
builds the map's corners and, on big maps, their edge grid (`MapCorners.of`: ~0.3 s on 2,016
vertices, cached per map object and per map content), and a process's first decisions load the
compiled kernels they call from numba's on-disk cache (~30-90 ms). `prepare` does both up front,
so that setup is paid (and measured, `scripts/bench_scale.py`) apart from the decisions. It builds
no corner-game table: those are solved node by node as decisions meet them
(`vistrack.policies.corner.table`).
"""

from __future__ import annotations

import numpy as np

from vistrack.envs.state import TrackingMap
from vistrack.policies.corner.table import warm_up
from vistrack.policies.map_corners import (
    MapCorners,
    edge_clearance,
    inside_obstacle,
    segments_clear,
    vertices_visible,
)


def prepare(tracking_map: TrackingMap, *, v_p: float = 1.0, v_e: float = 0.8) -> MapCorners:
    """Build `tracking_map`'s corners (and grid, on big maps) and load the kernels its decisions
    call (map queries, corner-game table, `solve_grid`, the pursuit fields between two points: the
    table nodes those meet for speeds v_p, v_e are solved, as a decision would); returns the
    corners. Idempotent."""
    from vistrack.policies.corner_pursuer import exact_corner
    from vistrack.policies.fields import field_headings

    mc = MapCorners.of(tracking_map)
    exact_corner(tracking_map)  # the corner-map test (its module loads once)
    np.ones((2, 2)) @ np.ones(2)  # BLAS starts its threads once per process (~5-8 ms)
    if len(mc.vertices):
        lo, hi = mc.vertices.min(axis=0), mc.vertices.max(axis=0)
        pts = lo + (hi - lo) * np.array([[0.31, 0.47], [0.73, 0.19]])
        vertices_visible(pts, mc)
        segments_clear(pts[:1], pts[1:], mc)
        edge_clearance(pts, mc)
        inside_obstacle(pts, mc)
        if mc.indexed:
            mc.index.shadow_distances(pts, pts[0])
        for weighting in ("time", "distance"):
            field_headings(mc, pts[:1], pts[1], v_p=v_p, v_e=v_e, weighting=weighting)
    warm_up()
    return mc
