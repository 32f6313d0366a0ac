"""The team assignment (`vistrack.policies.team.assign`) for every world of a batch at once.

Frame and units as in `vistrack.envs.batch.snapshot`. The expensive part, the local corner games
of every (pursuer, evader, corner) triple of every world, is one `fields.solve_local` call over
all worlds (one row per (world, pursuer, evader) pair, the evader of its row given per row, as the
batched fields do); stage 1's guarantees are array operations with the scalar `guarantee`'s
formulas. The two small assignment problems per world (stage 1 when two or more evaders are in
play, stage 2 for each evader with two or more pursuers) call the scalar module's own
`assign_evaders` / `assign_corners` on that world's rows, so every world's assignment is the
scalar one (tested: `tests/policies/test_batch_team.py`).

Teammates handed the same `BatchWorldState` object (as every batch loop of this package does)
share one computation (`batch_assign_shared`), as the scalar pursuers share `assign_shared`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from vistrack.policies.fields import LocalSolutions, solve_local
from vistrack.policies.map_corners import MapCorners, vertices_visible
from vistrack.policies.team import HORIZON, NEAR, assign_corners, assign_evaders

if TYPE_CHECKING:
    from vistrack.envs.batch.snapshot import BatchWorldState


@dataclass(frozen=True)
class BatchAssignment:
    """The team decision of worlds `rows` (R of them; pursuers in `state.pursuers` order).

    Attributes:
        rows: (R,) the worlds.
        evader: (R, n) agent index of the evader each pursuer tracks.
        corner: (R, n) convex-corner index each pursuer covers, -1: none.
        lead: (R, n) bool, the pursuer is its evader's lead.
        chase: (R, n) bool, the pursuer covers a corner none of its evader's pursuers sees.
        times: (R, n, m, M) T[i, e, c] (0: no local game; evaders in agent order, 0 for those out).
        local: the local solutions behind `times` (point = (r * n + i) * m + j).
    """

    rows: np.ndarray
    evader: np.ndarray
    corner: np.ndarray
    lead: np.ndarray
    chase: np.ndarray
    times: np.ndarray
    local: LocalSolutions


def pair_times(state: BatchWorldState, rows: np.ndarray, mc: MapCorners) -> tuple[np.ndarray, LocalSolutions]:
    """(R, n, m, M) tracking times of every pursuer against every evader in play, and the local
    solutions (one row per (world, pursuer, evader); rows of evaders out of play are skipped)."""
    pur, evs = state.pursuers, state.evaders
    n, m, r_count = len(pur), len(evs), len(rows)
    pos = state.positions[rows]
    p = np.repeat(pos[:, pur], m, axis=1).reshape(-1, 2)             # (R * n * m, 2), order (r, i, j)
    e = np.tile(pos[:, evs], (1, n, 1)).reshape(-1, 2)
    inside = np.repeat(state.in_play[rows][:, None, :], n, axis=1).reshape(-1)
    mask = np.broadcast_to(inside[:, None], (len(p), len(mc.vertices)))
    speeds = {float(state.max_speeds[k]) for k in evs}
    if len(speeds) != 1 or len({float(state.max_speeds[k]) for k in pur}) != 1:
        raise ValueError("team pursuers: every pursuer needs one speed and every evader one speed")
    loc = solve_local(mc, p, e, v_p=float(state.max_speeds[pur[0]]), v_e=speeds.pop(), mask=mask)
    times = np.zeros((r_count * n * m, len(mc.vertices)))
    times[loc.point, loc.corner] = loc.time
    return times.reshape(r_count, n, m, -1), loc


def guarantees(times: np.ndarray, sees: np.ndarray, dist: np.ndarray, horizon: float) -> np.ndarray:
    """Stage 1's g (R, n, m): `team.guarantee` of every (world, evader), minus `NEAR` * distance."""
    capped = np.minimum(times, horizon)
    has = times > 0
    worst = np.where(has, capped, np.inf).min(axis=3)
    return np.where(has.any(axis=3), worst, np.where(sees, horizon, 0.0)) - NEAR * dist


def batch_assign(state: BatchWorldState, rows: np.ndarray, horizon: float = HORIZON) -> BatchAssignment:
    """The scalar `assign` of each world in `rows` (see the module docstring)."""
    mc = MapCorners.of(state.map)
    pur, evs = state.pursuers, state.evaders
    n = len(pur)
    times, loc = pair_times(state, rows, mc)
    pos = state.positions[rows]
    d = pos[:, pur][:, :, None, :] - pos[:, evs][:, None, :, :]
    dist = np.hypot(d[..., 0], d[..., 1])
    sees = state.los[rows][:, pur][:, :, evs]
    g = guarantees(times, sees, dist, horizon)
    inside = state.in_play[rows]
    arrival = evader_arrivals(state, rows, mc)
    who = np.zeros((len(rows), n), dtype=np.int64)       # position among the evaders (agent order)
    corner = np.full((len(rows), n), -1, dtype=np.int64)
    lead = np.zeros((len(rows), n), dtype=bool)
    chase = np.zeros((len(rows), n), dtype=bool)
    for r in range(len(rows)):
        live = np.flatnonzero(inside[r])
        who[r] = live[assign_evaders(g[r][:, live])] if len(live) > 1 else live[0]
        for j in live:
            group = np.flatnonzero(who[r] == j)
            if not len(group):
                continue
            got, first, chasing = assign_corners(times[r, group, j], arrival[r, j], dist[r, group, j])
            corner[r, group] = got
            chase[r, group] = chasing
            lead[r, group[first]] = True
    return BatchAssignment(rows, np.asarray(evs)[who], corner, lead, chase, times, loc)


def evader_arrivals(state: BatchWorldState, rows: np.ndarray, mc: MapCorners) -> np.ndarray:
    """(R, m, M) `team.evader_arrival` of every evader of worlds `rows` (one sight call)."""
    evs = state.evaders
    e = state.positions[rows][:, evs].reshape(-1, 2)
    seen = vertices_visible(e, mc)
    d = np.hypot(mc.vertices[None, :, 0] - e[:, None, 0], mc.vertices[None, :, 1] - e[:, None, 1])
    v_e = np.repeat(state.max_speeds[evs][None, :], len(rows), axis=0).reshape(-1, 1)
    return np.where(seen, d / v_e, np.inf).reshape(len(rows), len(evs), -1)


_last: list[tuple[BatchWorldState, float, bytes, BatchAssignment]] = []


def batch_assign_shared(state: BatchWorldState, rows: np.ndarray, horizon: float = HORIZON) -> BatchAssignment:
    """`batch_assign`, computed once per snapshot and rows: teammates handed the same
    `BatchWorldState` object reuse the answer."""
    key = np.asarray(rows, dtype=np.int64).tobytes()
    if _last and _last[0][0] is state and _last[0][1] == horizon and _last[0][2] == key:
        return _last[0][3]
    out = batch_assign(state, rows, horizon)
    _last[:] = [(state, horizon, key, out)]
    return out
