"""Vectorised coordinated team pursuers ("team-field-time", "team-corner"; `vistrack.policies.team_pursuers`).

Frame and units as in `vistrack.envs.batch.snapshot`. Every world's assignment comes from
`team_assign.batch_assign_shared` (one local-game call for all worlds, shared by the teammates of
one snapshot); then the pursuer's heading in all worlds at once: the time-weighted field with the
scalar policy's per-world corner mask (its teammates' corners left out unless it is the lead),
with one evader row per world, and for "team-corner" the exact
local game at its own corner (`solve_local(exact=True)`, one call). The field reuses the
assignment's local solutions (`cached_field`) instead of solving them again. Each world's action equals
the scalar `TeamPursuer`'s on ``state.world(i)`` (tested: `tests/policies/test_batch_team.py`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from vistrack.policies.batch.base import BatchPolicyBase, agent_index, headings_to_actions, pick
from vistrack.policies.batch.team_assign import BatchAssignment, batch_assign_shared
from vistrack.policies.fields import _unit, solve_local
from vistrack.policies.map_corners import MapCorners
from vistrack.policies.team_pursuers import TeamPursuer

if TYPE_CHECKING:
    from vistrack.envs.batch.snapshot import BatchWorldState


class BatchTeamPursuer(BatchPolicyBase):
    """`TeamPursuer` in every world; `last` is the last `act`'s `BatchAssignment`."""

    def __init__(self, proto: TeamPursuer, name: str) -> None:
        super().__init__(proto.agent, name)
        self.mode = proto.mode
        self.evader_weight = float(proto.evader_weight)
        self.last: BatchAssignment | None = None

    def _act(self, obs: np.ndarray | None, state: BatchWorldState, rows: np.ndarray) -> np.ndarray:
        a = self.last = batch_assign_shared(state, rows)
        mc = MapCorners.of(state.map)
        k = agent_index(state, self.agent)
        i = int(np.flatnonzero(state.pursuers == k)[0])
        pos = state.positions[rows]
        me, ev = pos[:, k], a.evader[:, i]
        e = pick(pos, ev)
        v_p, v_e = float(state.max_speeds[k]), float(state.max_speeds[state.evaders[0]])
        mine = a.corner[:, i]
        out = np.empty((len(rows), 2), dtype=np.float32)
        todo = np.ones(len(rows), dtype=bool)
        chase = np.flatnonzero(a.chase[:, i] & ~a.lead[:, i])   # an unseen corner: to the evader
        if len(chase):
            out[chase] = headings_to_actions(e[chase] - me[chase])
            todo[chase] = False
        if self.mode == "corner":
            sel = np.flatnonzero((mine >= 0) & todo)
            if len(sel):
                only = np.zeros((len(sel), len(mc.vertices)), dtype=bool)
                only[np.arange(len(sel)), mine[sel]] = True
                loc = solve_local(mc, me[sel], e[sel], v_p=v_p, v_e=v_e, exact=True, mask=only)
                won = np.isfinite(loc.time)
                hit = sel[loc.point[won]]
                out[hit] = headings_to_actions(loc.heading[won])
                todo[hit] = False
        mask = np.ones((len(rows), len(mc.vertices)), dtype=bool)
        same = (a.evader == ev[:, None]) & (a.corner >= 0)
        same[:, i] = False
        r, j = np.nonzero(same & ~a.lead[:, i][:, None])
        mask[r, a.corner[r, j]] = False                           # teammates' corners, unless the lead
        sel = np.flatnonzero(todo)
        if len(sel):
            h = cached_field(a, sel, i, me[sel], e[sel], mask[sel], self.evader_weight)
            out[sel] = headings_to_actions(h)
        return out


def cached_field(a: BatchAssignment, sel: np.ndarray, i: int, me: np.ndarray, e: np.ndarray,
                 mask: np.ndarray, evader_weight: float) -> np.ndarray:
    """`fields.field_headings(weighting="time", mask=mask)` of pursuer i against its evader in
    assignment rows `sel`, from the assignment's local solutions instead of
    solving them again: the same triples in the same order (by point, then corner), with the same
    times and headings (a table row's answer does not depend on the rows beside it), then the
    field's own arithmetic (`field_headings`' tail), so the same headings bit for bit."""
    n = a.evader.shape[1]
    loc = a.local
    want = np.full(len(a.rows) * n, -1, dtype=np.int64)
    want[sel * n + i] = np.arange(len(sel))
    row = want[loc.point]
    keep = row >= 0
    row, corner = row[keep], loc.corner[keep]
    keep2 = mask[row, corner]
    row, time, heading = row[keep2], loc.time[keep][keep2], loc.heading[keep][keep2]
    total = np.zeros((len(sel), 2))
    w = np.where(np.isfinite(time), 1.0 / time, 0.0)
    np.add.at(total, row, w[:, None] * heading)
    u = _unit(e - me)
    f = _unit(total)
    fallback = ~np.any(f != 0, axis=1)
    h = _unit(f + evader_weight * u)
    return np.where((fallback | ~np.any(h != 0, axis=1))[:, None], u, h)
