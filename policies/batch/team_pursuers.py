"""Vectorised coordinated team pursuers ("team-field-time", "team-corner"; `vistrack.policies.team_pursuers`).

Frame and units as in `vistrack.envs.batch.snapshot`. Every world's assignment comes from
`team_assign.batch_assign_shared` (one local-game call for all worlds, shared by the teammates of
one snapshot); then the pursuer's heading in all worlds at once: the time-weighted field with the
scalar policy's per-world corner mask (its teammates' corners left out unless it is the lead),
with one evader row per world, and for "team-corner" the exact
local game at its own corner (`solve_local(exact=True)`, one call). The fields of every pursuer
are computed once per snapshot from the assignment's local solutions (`team_fields`), not solved
again and not once per teammate. Each world's action equals the scalar `TeamPursuer`'s on ``state.world(i)`` (tested: `tests/policies/test_batch_team.py`).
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
        sel = np.flatnonzero(todo)
        if len(sel):
            h = team_fields(a, pos, state.pursuers, len(mc.vertices), self.evader_weight)
            out[sel] = headings_to_actions(h[sel, i])
        return out


def field_masks(a: BatchAssignment, n_corners: int) -> np.ndarray:
    """(R, n, M) the corners each pursuer's field may use: all but its teammates' (those tracking
    its evader) own corners, unless it is the lead (the scalar `TeamPursuer`'s mask)."""
    r_count, n = a.evader.shape
    same = (a.evader[:, :, None] == a.evader[:, None, :]) & (a.corner[:, None, :] >= 0)   # (R, i, j)
    same &= ~np.eye(n, dtype=bool)[None] & ~a.lead[:, :, None]
    mask = np.ones((r_count, n, n_corners), dtype=bool)
    r, i, j = np.nonzero(same)
    mask[r, i, a.corner[r, j]] = False
    return mask


def team_fields(a: BatchAssignment, pos: np.ndarray, pursuers: np.ndarray, n_corners: int,
                evader_weight: float) -> np.ndarray:
    """(R, n, 2) every pursuer's field heading against its own evader (`pos`: the assignment rows'
    (R, A, 2) positions, `pursuers`: their agent indices), computed once per
    assignment (teammates share it): `fields.field_headings(weighting="time", mask=field_masks)`
    from the assignment's local solutions instead of solving them again: the same triples in the
    same order (by point, then corner), with the same times and headings (a table row's answer
    does not depend on the rows beside it), the same sums in the same order (`np.bincount` adds
    in input order, as `np.add.at`), then the field's own arithmetic (`field_headings`' tail),
    so the same headings bit for bit."""
    key = ("field", evader_weight)
    if key in a.memo:
        return a.memo[key]
    r_count, n = a.evader.shape
    loc = a.local
    keep = field_masks(a, n_corners).reshape(-1, n_corners)[loc.point, loc.corner]
    point, time, heading = loc.point[keep], loc.time[keep], loc.heading[keep]
    w = np.where(np.isfinite(time), 1.0 / time, 0.0)
    size = r_count * n
    total = np.stack([np.bincount(point, weights=w * heading[:, 0], minlength=size),
                      np.bincount(point, weights=w * heading[:, 1], minlength=size)], axis=1)
    me = pos[:, pursuers].reshape(-1, 2)
    e = np.take_along_axis(pos, a.evader[:, :, None], axis=1).reshape(-1, 2)
    u = _unit(e - me)
    f = _unit(total)
    fallback = ~np.any(f != 0, axis=1)
    h = _unit(f + evader_weight * u)
    out = np.where((fallback | ~np.any(h != 0, axis=1))[:, None], u, h).reshape(r_count, n, 2)
    a.memo[key] = out
    return out
