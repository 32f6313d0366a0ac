"""Vectorised model-predictive pursuer team ("team-mpc"; `vistrack.policies.team_mpc`).

Frame and units as in `vistrack.envs.batch.snapshot`. At a decision step of a world (its episode
step a multiple of `every`) the world's positions join one planner call for all such worlds of
the snapshot (`team_mpc.decide_shared`: teammates handed the same snapshot share it): the
threat rollouts of every deciding world form one rollout batch per model, the plans of every
threatened world one more. Between decisions each world holds its plan for `hold` steps, then
(and wherever no plan was taken) the batched `team-field-time` acts. Each world's action equals
the scalar `TeamMPC`'s on ``state.world(i)`` with the same history (tested:
`tests/policies/test_team_mpc.py`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, cast

import numpy as np

from vistrack.policies.batch.base import BatchPolicyBase, Seed, agent_index
from vistrack.policies.team_mpc import TEAM, TeamMPC, decide_shared, planner

if TYPE_CHECKING:
    from vistrack.envs.batch.snapshot import BatchWorldState


class BatchTeamMPC(BatchPolicyBase):
    """`TeamMPC` in every world; `plan` (B,) is each world's held joint plan (-1: none)."""

    def __init__(self, proto: TeamMPC) -> None:
        from vistrack.policies.batch import make_batch

        super().__init__(proto.agent, "team-mpc")
        self.params = proto.params
        self.team = cast(BatchPolicyBase, make_batch(TEAM, proto.agent))  # takes obs=None: it reads the state
        self.plan = np.zeros(0, dtype=np.int64)

    def reset(self, seed: Seed = None, mask: np.ndarray | None = None) -> None:
        super().reset(seed, mask)
        self.team.reset(seed, mask)

    def _start(self, rows: np.ndarray, seeds: list[int], state: BatchWorldState) -> None:
        if len(self.plan) != state.num_envs:
            self.plan = np.full(state.num_envs, -1, dtype=np.int64)
        self.plan[rows] = -1

    def _act(self, obs: np.ndarray | None, state: BatchWorldState, rows: np.ndarray) -> np.ndarray:
        if len(state.evaders) != 1:
            raise ValueError(f"team-mpc plans against one evader; this env has {len(state.evaders)}")
        prm = self.params
        pur = state.pursuers
        k = agent_index(state, self.agent)
        i = int(np.flatnonzero(pur == k)[0])
        e = int(state.evaders[0])
        game = (state.map, float(state.dt), float(state.radius), float(state.max_speeds[pur[0]]),
                float(state.max_speeds[e]), len(pur))
        p = planner(prm, game)
        step = state.step[rows]
        now = rows[step % prm.every == 0]
        if len(now):
            pos = state.positions[now][:, [*pur.tolist(), e]]
            self.plan[now] = decide_shared(p, state, pos)
        out = self.team.act(obs, state)[rows]
        held = (self.plan[rows] >= 0) & (step % prm.every < prm.hold)
        if held.any():
            mine = p.plans[self.plan[rows[held]], i]
            out[held] = np.where(np.isnan(mine), out[held], mine)
        return out
