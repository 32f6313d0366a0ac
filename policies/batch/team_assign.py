"""The team assignment (`vistrack.policies.team.assign`) for every world of a batch at once.

Frame and units as in `vistrack.envs.batch.snapshot`. Stage 1 needs only distances; then the
expensive part, the local corner games of every pursuer against the evader it was assigned, is
one `fields.solve_local` call over all worlds (one row per (world, pursuer), the evader of its row
given per row, as the batched fields do): n rows per world, as n independent field pursuers
need, not n * m. The two small assignment problems of every world (stage 1, and stage 2 for
every (world, evader) pair) are array operations over all worlds at once (`team_solve`: for
small teams every assignment is enumerated as an array; the scalar `assign` runs the same
functions with one world), so every world's assignment is the scalar one, ties included
(tested: `tests/policies/test_batch_team.py`).

Teammates handed the same `BatchWorldState` object (as every batch loop of this package does)
share one computation (`batch_assign_shared`), as the scalar pursuers share `assign_shared`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from vistrack.policies import team_solve
from vistrack.policies.fields import LocalSolutions, solve_local
from vistrack.policies.map_corners import MapCorners, vertices_visible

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
        times: (R, n, M) T[i, c] of each pursuer against its own evader (0: no local game).
        local: the local solutions behind `times` (point = r * n + i).
        memo: what the teammates of one snapshot derive from it once (e.g. every pursuer's field,
            `team_pursuers.team_fields`), keyed by what it depends on.
    """

    rows: np.ndarray
    evader: np.ndarray
    corner: np.ndarray
    lead: np.ndarray
    chase: np.ndarray
    times: np.ndarray
    local: LocalSolutions
    memo: dict = field(default_factory=dict, compare=False, repr=False)


def pair_times(state: BatchWorldState, rows: np.ndarray, mc: MapCorners,
               evader: np.ndarray | None = None, sees: np.ndarray | None = None
               ) -> tuple[np.ndarray, LocalSolutions]:
    """Tracking times of pursuers against evaders, and the local solutions behind them.

    Args:
        state, rows, mc: the snapshot, its worlds, the map's corners.
        evader: (R, n) agent index of the evader of each pursuer: times (R, n, M), one local-game
            row per (world, pursuer), point r * n + i. None: every pursuer against every evader
            in play, times (R, n, m, M) (0 for evaders out of play), point (r * n + i) * m + j.
        sees: with `evader`, optionally (R, n, M) the corners each pursuer and its evader both see
            (`solve_local(sees=...)`: the caller's sight tests, not repeated).
    """
    pur = state.pursuers
    n, r_count = len(pur), len(rows)
    pos = state.positions[rows]
    if evader is None:
        evs = state.evaders
        m = len(evs)
        p = np.repeat(pos[:, pur], m, axis=1).reshape(-1, 2)             # (R * n * m, 2), order (r, i, j)
        e = np.tile(pos[:, evs], (1, n, 1)).reshape(-1, 2)
        inside = np.repeat(state.in_play[rows][:, None, :], n, axis=1).reshape(-1)
        shape: tuple[int, ...] = (r_count, n, m, -1)
    else:
        p = pos[:, pur].reshape(-1, 2)
        e = np.take_along_axis(pos, np.asarray(evader)[:, :, None], axis=1).reshape(-1, 2)
        inside = np.ones(len(p), dtype=bool)
        shape = (r_count, n, -1)
    mask = np.broadcast_to(inside[:, None], (len(p), len(mc.vertices)))
    evs_all = state.evaders
    speeds = {float(state.max_speeds[k]) for k in evs_all}
    if len(speeds) != 1 or len({float(state.max_speeds[k]) for k in pur}) != 1:
        raise ValueError("team pursuers: every pursuer needs one speed and every evader one speed")
    both = None if sees is None or evader is None else np.asarray(sees).reshape(len(p), -1)
    loc = solve_local(mc, p, e, v_p=float(state.max_speeds[pur[0]]), v_e=speeds.pop(), mask=mask, sees=both)
    times = np.zeros((len(p), len(mc.vertices)))
    times[loc.point, loc.corner] = loc.time
    return times.reshape(shape), loc


def batch_assign(state: BatchWorldState, rows: np.ndarray) -> BatchAssignment:
    """The scalar `assign` of each world in `rows` (see the module docstring)."""
    mc = MapCorners.of(state.map)
    pur, evs = state.pursuers, state.evaders
    n, m, r_count = len(pur), len(evs), len(rows)
    pos = state.positions[rows]
    d = pos[:, pur][:, :, None, :] - pos[:, evs][:, None, :, :]
    dist = np.hypot(d[..., 0], d[..., 1])                                   # (R, n, m)
    inside = state.in_play[rows]
    who = team_solve.assign_evaders(dist, inside)                           # position among the evaders
    e_sees = vertices_visible(pos[:, evs].reshape(-1, 2), mc).reshape(r_count, m, -1)   # each evader once
    p_sees = vertices_visible(pos[:, pur].reshape(-1, 2), mc).reshape(r_count, n, -1)
    both = p_sees & np.take_along_axis(e_sees, who[:, :, None], axis=1)     # (R, n, M): V* of each pair
    times, loc = pair_times(state, rows, mc, np.asarray(evs)[who], both)    # (R, n, M), against its evader
    group = (who[:, None, :] == np.arange(m)[None, :, None]) & inside[:, :, None]      # (R, m, n)
    arrival = evader_arrivals(state, rows, mc, e_sees)                      # (R, m, M)
    corner, lead_, chase_ = team_solve.assign_corners(
        np.where(group[..., None], times[:, None], 0.0).reshape(r_count * m, n, -1), group.reshape(r_count * m, n),
        arrival.reshape(r_count * m, -1), dist.transpose(0, 2, 1).reshape(r_count * m, n))
    corner = np.where(group, corner.reshape(r_count, m, n), -1).max(axis=1)
    lead = np.asarray(lead_.reshape(r_count, m, n).any(axis=1))
    chase = np.asarray(chase_.reshape(r_count, m, n).any(axis=1))
    return BatchAssignment(rows, np.asarray(evs)[who], corner, lead, chase, times, loc)


def evader_arrivals(state: BatchWorldState, rows: np.ndarray, mc: MapCorners,
                    seen: np.ndarray | None = None) -> np.ndarray:
    """(R, m, M) `team.evader_arrival` of every evader of worlds `rows` (one sight call, or
    `seen` (R, m, M): the evaders' `vertices_visible`, already computed)."""
    evs = state.evaders
    e = state.positions[rows][:, evs].reshape(-1, 2)
    seen = vertices_visible(e, mc) if seen is None else np.asarray(seen).reshape(len(e), -1)
    d = np.hypot(mc.vertices[None, :, 0] - e[:, None, 0], mc.vertices[None, :, 1] - e[:, None, 1])
    v_e = np.repeat(state.max_speeds[evs][None, :], len(rows), axis=0).reshape(-1, 1)
    return np.where(seen, d / v_e, np.inf).reshape(len(rows), len(evs), -1)


_last: list[tuple[BatchWorldState, bytes, BatchAssignment]] = []


def batch_assign_shared(state: BatchWorldState, rows: np.ndarray) -> BatchAssignment:
    """`batch_assign`, computed once per snapshot and rows: teammates handed the same
    `BatchWorldState` object reuse the answer."""
    key = np.asarray(rows, dtype=np.int64).tobytes()
    if _last and _last[0][0] is state and _last[0][1] == key:
        return _last[0][2]
    out = batch_assign(state, rows)
    _last[:] = [(state, key, out)]
    return out
