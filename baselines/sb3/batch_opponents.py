"""Opponents of a batched learner: one batched policy per pool member, drawn per world per episode.

The members are `vistrack.policies.make_batch` policies (``reset(seed, mask)``, ``act(obs (B, d),
state) -> (B, 2)``, row i = the scalar policy on ``state.world(i)``; a scalar-loop fallback for
policies without a vectorised form, ``vectorised = False``).

`OpponentPool` draws, for each world whose episode starts, a member of the pool and a policy seed
from the world's own generator, exactly as the scalar single-agent view does from its
``np_random`` (``vistrack.baselines.sb3.single_agent``): first the member index (only for a pool
of several), then the seed; the drawn member is reset in that world with that seed. Each member
acts only in the worlds that drew it: the others are marked done in the state it is given, so it
neither computes them nor advances its memory there.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from vistrack.envs.batch.snapshot import BatchWorldState

SEED_BOUND = 2**31 - 1
"""Policy seeds are drawn in [0, SEED_BOUND), as in the scalar single-agent view."""


class OpponentPool:
    """The policies of one opponent agent in B worlds: a pool, one member drawn per world per episode.

    Args:
        names: the pool (registry names or model paths); one name is a fixed opponent.
        agent: the opponent's agent id.
        num_envs: number of worlds B.
    """

    def __init__(self, names: Sequence[str], agent: str, num_envs: int) -> None:
        if not names:
            raise ValueError(f"the opponent pool of {agent} is empty")
        self.names = tuple(names)
        self.agent = agent
        self.num_envs = num_envs
        from vistrack.policies import make_batch

        self.members = [make_batch(n, agent) for n in self.names]
        self.choice = np.zeros(num_envs, dtype=np.int64)
        self.seeds = np.zeros(num_envs, dtype=np.int64)

    @property
    def vectorised(self) -> bool:
        """Whether every member has a vectorised batched form."""
        return all(bool(getattr(m, "vectorised", True)) for m in self.members)

    def start(self, rows: np.ndarray, rngs: Sequence[np.random.Generator]) -> None:
        """New episodes in worlds `rows`: draw each one's member and policy seed, reset them."""
        if not len(rows):
            return
        k = len(self.members)
        for i in rows:
            rng = rngs[int(i)]
            self.choice[i] = int(rng.integers(k)) if k > 1 else 0
            self.seeds[i] = int(rng.integers(SEED_BOUND))
        for j, member in enumerate(self.members):
            mask = np.zeros(self.num_envs, dtype=bool)
            mask[rows] = self.choice[rows] == j
            if mask.any():
                member.reset(self.seeds, mask=mask)

    def act(self, obs: np.ndarray, state: BatchWorldState, active: np.ndarray) -> np.ndarray:
        """(B, 2) float32 actions of the drawn members (zero in worlds not `active`)."""
        out = np.zeros((self.num_envs, 2), dtype=np.float32)
        for j, member in enumerate(self.members):
            mine = active & (self.choice == j)
            if not mine.any():
                continue
            mine_state = dataclasses.replace(state, done=state.done | ~mine)
            got = np.asarray(member.act(obs, mine_state), dtype=np.float32)
            out[mine] = got[mine]
        return out

    def drawn(self, i: int) -> str:
        """The name world i plays against in its current episode."""
        return self.names[int(self.choice[i])]
