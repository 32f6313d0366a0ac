"""Vectorised team-aware evader "team-split" (`vistrack.policies.team_evaders.TeamSplitEvader`).

Frame and units as in `vistrack.envs.batch.snapshot`. The local games of every (world, pursuer,
evader) pair come from one `fields.solve_local` call (`team_assign.pair_times`, the team pursuers'
form, shared by the evaders of one snapshot); covers and the split choice are array operations with
the scalar policy's formulas and tie rules (`np.lexsort` per world); the move at the chosen corner
is `team_escape.escape_moves`, the scalar `evaders.escape_action` as array operations over the
worlds (it was a Python loop over worlds, a third of a `team-split` decision). Each world's action equals the scalar
policy's on ``state.world(i)`` (tested: `tests/policies/test_team_evaders.py`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from vistrack.policies.batch.base import BatchPolicyBase, agent_index, headings_to_actions, nearest, pick
from vistrack.policies.batch.team_assign import pair_times
from vistrack.policies.batch.team_escape import escape_moves
from vistrack.policies.map_corners import MapCorners, vertices_visible
from vistrack.policies.team_evaders import TeamSplitEvader

if TYPE_CHECKING:
    from vistrack.envs.batch.snapshot import BatchWorldState

_last: list[tuple[BatchWorldState, bytes, tuple[np.ndarray, np.ndarray, np.ndarray]]] = []


def split_choices(state: BatchWorldState, rows: np.ndarray, mc: MapCorners) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(corner (R, m), cover (R, m, M), best pursuer row (R, m, M)) of every evader of worlds `rows`
    (`team_evaders.choose_corners` per world; corner -1: none in sight or out of play)."""
    key = np.asarray(rows, dtype=np.int64).tobytes()
    if _last and _last[0][0] is state and _last[0][1] == key:
        return _last[0][2]
    evs = state.evaders
    r_count, m, n_c = len(rows), len(evs), len(mc.vertices)
    times, _ = pair_times(state, rows, mc)                     # (R, n, m, M)
    cover = times.max(axis=1)
    best = times.argmax(axis=1)
    pos = state.positions[rows]
    e = pos[:, evs]                                            # (R, m, 2)
    seen = vertices_visible(e.reshape(-1, 2), mc).reshape(r_count, m, n_c)
    cover[~seen] = -1.0
    d = np.hypot(mc.vertices[None, None, :, 0] - e[..., None, 0], mc.vertices[None, None, :, 1] - e[..., None, 1])
    inside = state.in_play[rows]
    taken = np.zeros((r_count, n_c), dtype=bool)
    corner = np.full((r_count, m), -1, dtype=np.int64)
    for j in range(m):
        s = seen[:, j] & inside[:, j][:, None]
        free = s & ~taken
        pool = np.where(free.any(axis=1)[:, None], free, s)
        first = np.lexsort((d[:, j], cover[:, j], ~pool), axis=-1)[:, 0]
        ok = pool.any(axis=1)
        corner[ok, j] = first[ok]
        taken[np.flatnonzero(ok), first[ok]] = True
    out = (corner, cover, best)
    _last[:] = [(state, key, out)]
    return out


class BatchTeamSplit(BatchPolicyBase):
    """`TeamSplitEvader` in every world."""

    def __init__(self, proto: TeamSplitEvader, name: str) -> None:
        super().__init__(proto.agent, name)

    def _act(self, obs: np.ndarray | None, state: BatchWorldState, rows: np.ndarray) -> np.ndarray:
        mc = MapCorners.of(state.map)
        k = agent_index(state, self.agent)
        j = int(np.flatnonzero(state.evaders == k)[0])
        pos = state.positions[rows]
        e = pos[:, k]
        p_near = pick(pos, nearest(pos, e, state.pursuers))
        out = headings_to_actions(e - p_near)                   # away from the nearest pursuer
        if not len(mc.vertices):
            return out
        corner, cover, best = split_choices(state, rows, mc)
        v_e = float(state.max_speeds[k])
        clearance = max(3.0 * float(state.radius), 0.05)
        w = np.flatnonzero(corner[:, j] >= 0)
        if not len(w):
            return out
        c = corner[w, j]
        t = cover[w, j, c]
        covered = t > 0                                         # else no pursuer sees c: round it away from the nearest
        q = np.where(covered[:, None], pos[w, state.pursuers[best[w, j, c]]], p_near[w])
        r_e = np.hypot(e[w, 0] - mc.vertices[c, 0], e[w, 1] - mc.vertices[c, 1])
        with np.errstate(invalid="ignore"):
            tangent = covered & np.isfinite(t) & (t < 0.999 * r_e / v_e)
        out[w] = escape_moves(mc, c, t, tangent, q, e[w], v_e, clearance)
        return out
