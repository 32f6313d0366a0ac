"""Vectorised to-corner and tangent evaders (`vistrack.policies.evaders`) in every world.

Frame and units as in `vistrack.envs.batch.snapshot`. The costly part, which corners each evader
and each pursuer sees (`vertices_visible` of the B evaders and B pursuers, compiled) and which of
them the pursuer sees around (polar angles in every corner's frame), runs on (B, M) arrays; the
last step, the heading round the chosen corner (`evaders.around_heading`, a few scalar angle
operations), runs per world with the scalar function itself. Actions equal the scalar policy's.

The tangent evader off the corner map: every world's local corner games in one
`fields.solve_local` call (one evader row per world: the compiled visibility, one table lookup,
the unsure rows of all worlds in one `solve_grid` call), then per world the scalar
`evaders.escape_action` on that world's corners. On the corner map it plays the exact game: one
table test for all worlds (`CornerTable.surely_wins`: deep inside the pursuer's winning region no
solve is needed), where the table is not sure the scalar solver's answers for all of them at once
(`corner.rows.solve_rows`), the scalar `evaders.exact_escape_action` (the exact scalar solve,
shared with the corner pursuer of the same step through `solve_memo`) only for class 2; then per
world the scalar `evaders.escape_action`.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from vistrack.policies.base import heading_to_action
from vistrack.policies.batch.base import (
    BatchPolicyBase,
    agent_index,
    headings_to_actions,
    nearest,
    pick,
)
from vistrack.policies.corner import Corner
from vistrack.policies.corner.grid import CLASS1, STAR
from vistrack.policies.corner.rows import FALLBACK, solve_rows
from vistrack.policies.corner.table import table
from vistrack.policies.corner_pursuer import exact_corner
from vistrack.policies.evaders import (
    TangentEvader,
    ToCornerEvader,
    around_heading,
    escape_action,
    exact_escape_action,
)
from vistrack.policies.fields import solve_local
from vistrack.policies.map_corners import MapCorners, polar, vertices_visible

if TYPE_CHECKING:
    from vistrack.envs.batch.snapshot import BatchWorldState


class BatchToCorner(BatchPolicyBase):
    """`ToCornerEvader` in every world (see the module docstring)."""

    def __init__(self, proto: ToCornerEvader, name: str) -> None:
        super().__init__(proto.agent, name)

    def _act(self, obs: np.ndarray | None, state: BatchWorldState, rows: np.ndarray) -> np.ndarray:
        k = agent_index(state, self.agent)
        pos = state.positions[rows]
        e = pos[:, k]
        p = pick(pos, nearest(pos, e, state.pursuers))
        away = headings_to_actions(e - p)
        mc = MapCorners.of(state.map)
        m = len(mc.vertices)
        if m == 0:
            return away
        seen = vertices_visible(e, mc)
        p_sees = vertices_visible(p, mc)
        r = len(rows)
        local = mc.to_local(np.repeat(p, m, axis=0), np.tile(np.arange(m), r)).reshape(r, m, 2)
        psi = polar(local)
        in_star = p_sees & (psi >= np.pi - mc.wedge) & (psi <= np.pi)
        ok = seen & ~in_star
        d = np.where(ok, np.hypot(mc.vertices[None, :, 0] - e[:, None, 0], mc.vertices[None, :, 1] - e[:, None, 1]),
                     np.inf)
        best = np.argmin(d, axis=1)
        clearance = max(3.0 * float(state.radius), 0.05)
        out = away
        for j in np.flatnonzero(ok.any(axis=1)):
            corner = mc.corners[int(best[j])]
            out[j] = heading_to_action(around_heading(corner, p[j], e[j], clearance))
        return out


class BatchTangent(BatchPolicyBase):
    """`TangentEvader` in every world (see the module docstring)."""

    def __init__(self, proto: TangentEvader, name: str) -> None:
        super().__init__(proto.agent, name)

    def _act(self, obs: np.ndarray | None, state: BatchWorldState, rows: np.ndarray) -> np.ndarray:
        k = agent_index(state, self.agent)
        pos = state.positions[rows]
        e = pos[:, k]
        near = nearest(pos, e, state.pursuers)
        p = pick(pos, near)
        v_e = float(state.max_speeds[k])
        clearance = max(3.0 * float(state.radius), 0.05)
        out = np.empty((len(rows), 2), dtype=np.float32)
        corner = exact_corner(state.map)
        if corner is not None:
            return self._exact(corner, state, p, e, near, v_e, clearance, out)
        mc = MapCorners.of(state.map)
        for j in np.unique(near):  # one call per pursuer speed (a group of worlds)
            sel = np.flatnonzero(near == j)
            loc = solve_local(mc, p[sel], e[sel], v_p=float(state.max_speeds[j]), v_e=v_e)
            r_e = np.hypot(*(e[sel][loc.point] - mc.vertices[loc.corner]).T)
            tangent = np.isfinite(loc.time) & (loc.time < 0.999 * r_e / v_e)
            bounds = np.searchsorted(loc.point, np.arange(len(sel) + 1))
            for w, i in enumerate(sel):
                a, b = bounds[w], bounds[w + 1]
                corners = [mc.corners[c] for c in loc.corner[a:b]]
                out[i] = escape_action(corners, loc.time[a:b], tangent[a:b], p[i], e[i], v_e, clearance)
        return out

    @staticmethod
    def _exact(corner: Corner, state: BatchWorldState, p: np.ndarray, e: np.ndarray, near: np.ndarray, v_e: float,
               clearance: float, out: np.ndarray) -> np.ndarray:
        """The corner map: one table test (`surely_wins`) for all worlds; where it is not sure, the
        scalar solver's answers for all of them at once (`corner.rows.solve_rows`: `solve`'s own
        answers where they are straight runs), the scalar `solve` (through the policy's own
        `exact_escape_action`) only for the rest; then the scalar `escape_action` per world."""
        p_ex = np.array([corner.to_local(x) for x in p]).reshape(-1, 2)  # each point as the scalar policy maps it
        e_ex = np.array([corner.to_local(x) for x in e]).reshape(-1, 2)
        for j in np.unique(near):  # one table per pursuer speed
            sel = np.flatnonzero(near == j)
            v_p = float(state.max_speeds[j])
            sure = table(corner.wedge_angle, v_e / v_p).surely_wins(p_ex[sel], e_ex[sel])
            unsure = sel[~sure]
            sol = solve_rows(p_ex[unsure], e_ex[unsure], wedge_angle=corner.wedge_angle, v_p=v_p, v_e=v_e)
            code = np.full(len(p), STAR)  # surely won: T* = inf, as the scalar policy takes it
            time = np.full(len(p), np.inf)
            code[unsure], time[unsure] = sol.code, sol.time
            for i in sel:
                if code[i] == FALLBACK:
                    out[i] = exact_escape_action(corner, p[i], e[i], p_ex[i], e_ex[i], v_p, v_e, clearance, False)
                    continue
                t = float(time[i])  # surely won (inf), or solve's straight answer
                tangent = code[i] == CLASS1 and 0 < t < math.inf
                out[i] = escape_action([corner], np.array([t]), np.array([tangent]), p[i], e[i], v_e, clearance)
        return out
