"""Vectorised max-min-escape pursuer (`vistrack.policies.pursuers.MaxMinEscapePursuer`).

Frame and units as in `vistrack.envs.batch.snapshot`. All worlds' candidate moves (1 + n_headings
each) are tested at once: the map queries of `vistrack.policies.map_corners` take the (R x C)
candidates as one flat array of points, and the shadow-ray escape times are the scalar
`shadow_escape_times`'s arithmetic with each candidate's own evader, so world i's action is the
scalar policy's on ``state.world(i)`` bit for bit (`tests/policies/test_batch_maxmin.py`). On
indexed (big) maps the compiled shadow query takes one evader at a time: those worlds call the
scalar `shadow_escape_times` one by one (the same numbers).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from vistrack.policies.batch.base import BatchPolicyBase, agent_index, headings_to_actions, nearest, pick
from vistrack.policies.map_corners import (
    MapCorners,
    cross2,
    edge_clearance,
    inside_obstacle,
    segments_clear,
    vertices_visible,
)
from vistrack.policies.pursuers import MaxMinEscapePursuer, shadow_escape_times

if TYPE_CHECKING:
    from vistrack.envs.batch.snapshot import BatchWorldState


def batch_shadow_times(cand: np.ndarray, e: np.ndarray, v_e: np.ndarray, mc: MapCorners) -> np.ndarray:
    """(R, C, 2) candidates, (R, 2) evaders, (R,) evader speeds -> (R, C) escape times
    (`shadow_escape_times` row by row, with the same float operations)."""
    r, c = cand.shape[:2]
    if mc.indexed and len(mc.vertices):
        return np.stack([shadow_escape_times(cand[i], e[i], float(v_e[i]), mc) for i in range(r)]) \
            if r else np.zeros((0, c))
    flat = cand.reshape(-1, 2)
    ef = np.repeat(e, c, axis=0)                       # each candidate's own evader
    vf = np.repeat(v_e, c)
    out = np.full(len(flat), np.inf)
    if len(mc.vertices):
        seen = vertices_visible(flat, mc)              # (N, M)
        ray = mc.vertices[None] - flat[:, None]
        side_prev = cross2(ray, (mc.prev - mc.vertices)[None])
        side_next = cross2(ray, (mc.next - mc.vertices)[None])
        occluding = seen & (side_prev * side_next >= 0)
        rx, ry = ray[..., 0], ray[..., 1]
        n2 = np.maximum(rx * rx + ry * ry, 1e-300)
        relx = ef[:, 0:1] - mc.vertices[None, :, 0]
        rely = ef[:, 1:2] - mc.vertices[None, :, 1]
        s = np.maximum((rx * relx + ry * rely) / n2, 0.0)
        dist = np.hypot(ef[:, 0:1] - (mc.vertices[None, :, 0] + s * rx), ef[:, 1:2] - (mc.vertices[None, :, 1] + s * ry))
        out = np.where(occluding, dist / vf[:, None], np.inf).min(axis=1)
    sees_e = segments_clear(flat, ef, mc)
    return np.where(sees_e, out, 0.0).reshape(r, c)


class BatchMaxMinEscape(BatchPolicyBase):
    """`MaxMinEscapePursuer` in every world (see the module docstring)."""

    def __init__(self, proto: MaxMinEscapePursuer, name: str) -> None:
        super().__init__(proto.agent, name)
        self._dirs = proto._dirs.copy()  # (1 + n_headings, 2): standing still first

    def _act(self, obs: np.ndarray | None, state: BatchWorldState, rows: np.ndarray) -> np.ndarray:
        k = agent_index(state, self.agent)
        pos = state.positions[rows]
        p = pos[:, k]
        who = nearest(pos, p, state.evaders)
        e, v_e = pick(pos, who), np.asarray(state.max_speeds, dtype=np.float64)[who]
        mc = MapCorners.of(state.map)
        cand = p[:, None, :] + (float(state.max_speeds[k]) * float(state.dt) * self._dirs)[None]
        flat = cand.reshape(-1, 2)
        ok = ~inside_obstacle(flat, mc) & (edge_clearance(flat, mc) >= float(state.radius))
        if state.map.bounds is not None:
            x0, y0, x1, y1 = state.map.bounds
            rad = float(state.radius)
            ok &= ((flat[:, 0] >= x0 + rad) & (flat[:, 0] <= x1 - rad)
                   & (flat[:, 1] >= y0 + rad) & (flat[:, 1] <= y1 - rad))
        ok = ok.reshape(cand.shape[:2])
        ok[:, 0] = True  # standing still is always possible
        esc = np.where(ok, batch_shadow_times(cand, e, v_e, mc), -np.inf)
        best = esc.max(axis=1, keepdims=True)
        d = cand - e[:, None]
        close = np.where(np.isclose(esc, best, rtol=0.0, atol=1e-9) | ((esc == best) & np.isinf(best)),
                         np.hypot(d[..., 0], d[..., 1]), np.inf)
        return headings_to_actions(self._dirs[np.argmin(close, axis=1)])
