"""Vectorised pursuit-field pursuers ("field-distance", "field-time"; `vistrack.policies.fields`) and
the corner pursuer ("corner", `vistrack.policies.corner_pursuer`; off the corner map the
distance-weighted field, on it `corner_map`).

Frame and units as in `vistrack.envs.batch.snapshot`. All worlds in one call of
`fields.field_headings` with one evader row per world: the shared convex corners of every world
(`vertices_visible` of the B pursuers and B evaders, compiled), one table lookup for every
(world, corner) pair (`corner.table.TableStack`), the table's unsure rows of all worlds solved by
`solve_grid` in one call (field-distance: only the unsure corners its weighting needs), and the
weighting per world in the scalar policy's order. Each world's heading is the scalar policy's: the same arithmetic row by row; `solve_grid`
answers a row the same whichever rows share its call (tested: batched == scalar exactly).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from vistrack.policies.batch.base import (
    BatchPolicyBase,
    Seed,
    agent_index,
    headings_to_actions,
    nearest,
    pick,
)
from vistrack.policies.batch.corner_map import CornerMapPlans
from vistrack.policies.corner_pursuer import CornerPursuer, exact_corner
from vistrack.policies.fields import FieldPursuer, field_headings
from vistrack.policies.map_corners import MapCorners

if TYPE_CHECKING:
    from vistrack.envs.batch.snapshot import BatchWorldState


def field_actions(state: BatchWorldState, rows: np.ndarray, agent: str, *, weighting: str,
                  evader_weight: float, exact: bool) -> tuple[np.ndarray, np.ndarray]:
    """(actions (R, 2), fallback (R,)) of `FieldPursuer` for `agent` in worlds `rows`."""
    k = agent_index(state, agent)
    pos = state.positions[rows]
    me = pos[:, k]
    ev = nearest(pos, me, state.evaders, state.in_play[rows])
    mc = MapCorners.of(state.map)
    actions = np.empty((len(rows), 2), dtype=np.float32)
    fallback = np.empty(len(rows), dtype=bool)
    for j in np.unique(ev):  # one call per evader speed (one evader today)
        sel = ev == j
        h, fb = field_headings(mc, me[sel], pick(pos[sel], ev[sel]), v_p=float(state.max_speeds[k]),
                               v_e=float(state.max_speeds[j]), weighting=weighting,
                               evader_weight=evader_weight, exact=exact)
        actions[sel] = headings_to_actions(h)
        fallback[sel] = fb
    return actions, fallback


class BatchField(BatchPolicyBase):
    """`FieldPursuer` in every world; `last_fallback` (B,) as the scalar policy's, per world."""

    def __init__(self, proto: FieldPursuer, name: str) -> None:
        super().__init__(proto.agent, name)
        self.weighting = proto.weighting
        self.evader_weight = float(proto.evader_weight)
        self.exact = bool(proto.exact)
        self.last_fallback = np.zeros(0, dtype=bool)

    def _start(self, rows: np.ndarray, seeds: list[int], state: BatchWorldState) -> None:
        if len(self.last_fallback) != state.num_envs:
            self.last_fallback = np.zeros(state.num_envs, dtype=bool)
        self.last_fallback[rows] = False

    def _act(self, obs: np.ndarray | None, state: BatchWorldState, rows: np.ndarray) -> np.ndarray:
        actions, fb = field_actions(state, rows, self.agent, weighting=self.weighting,
                                    evader_weight=self.evader_weight, exact=self.exact)
        self.last_fallback[rows] = fb
        return actions


class BatchCorner(BatchPolicyBase):
    """`CornerPursuer` in every world; `solver_errors` (B,) counts its scalar copies' would-be
    `solver_errors` per world (solves that raised RuntimeError, since the world was seeded).

    Off the corner map the scalar policy is the distance-weighted field without the evader term,
    and so is this one, vectorised. On the corner map its receding-horizon plans are kept per world
    as arrays (`corner_map.CornerMapPlans`: the scalar solver's own answers, `corner.rows`, the
    scalar `solve` only for class 2).
    """

    def __init__(self, proto: CornerPursuer, name: str) -> None:
        super().__init__(proto.agent, name)
        self._plans = CornerMapPlans(proto.agent, bool(proto.commit))

    @property
    def solver_errors(self) -> np.ndarray:
        return self._plans.solver_errors

    def reset(self, seed: Seed = None, mask: np.ndarray | None = None) -> None:
        super().reset(seed, mask)
        if mask is None and len(self._plans.kind):
            self._plans.solver_errors[:] = 0

    def _start(self, rows: np.ndarray, seeds: list[int], state: BatchWorldState) -> None:
        if len(self._plans.kind) != state.num_envs:
            self._plans.resize(state.num_envs)
        self._plans.clear(rows)

    def _act(self, obs: np.ndarray | None, state: BatchWorldState, rows: np.ndarray) -> np.ndarray:
        corner = exact_corner(state.map)
        if corner is not None:
            return self._plans.act(state, rows, corner)
        return field_actions(state, rows, self.agent, weighting="distance", evader_weight=0.0, exact=False)[0]
