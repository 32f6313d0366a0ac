"""Opponents of a batched learner: one batched policy per pool member, drawn per world per episode.

Batched policy protocol (what `vistrack.policies.make_batch` gives; agreed in the wave's status
notes):

    p.reset(seed, mask=None)   # seed: (B,) ints (world i's episode seed); mask: (B,) bool, only
                               # those worlds start a new episode; None: every world
    p.act(obs (B, D) float32, state: BatchWorldState) -> (B, 2) actions in [-1, 1]^2

Row i of ``act`` is what the scalar policy ``make(name, agent)`` reset with ``seed[i]`` returns on
``state.world(i)`` after the same history. Where `vistrack.policies` has no ``make_batch`` (or it
gives no batched form of a name), `ScalarLoop` is that form: one scalar policy per world, built
when a world first draws it.

`OpponentPool` draws, for each world whose episode starts, a member of the pool and a policy seed
from the world's own generator, exactly as the scalar single-agent view does from its
``np_random`` (``vistrack.baselines.sb3.single_agent``): first the member index (only for a pool
of several), then the seed. Every member acts on the whole batch; the rows of the worlds that
drew it are kept.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from vistrack.envs.batch.snapshot import BatchWorldState
from vistrack.policies.base import Policy
from vistrack.policies.registry import make

SEED_BOUND = 2**31 - 1
"""Policy seeds are drawn in [0, SEED_BOUND), as in the scalar single-agent view."""


class ScalarLoop:
    """The batched form of any scalar policy: one instance per world (built on first use).

    Args:
        name: registry name or model path.
        agent: the agent id it controls.
        num_envs: number of worlds B.
    """

    vectorised = False

    def __init__(self, name: str, agent: str, num_envs: int) -> None:
        self.name, self.agent, self.num_envs = name, agent, num_envs
        self._spare: Policy | None = make(name, agent)  # fails early on a bad name; the first world's
        self._policies: list[Policy | None] = [None] * num_envs
        self._live = np.zeros(num_envs, dtype=bool)

    def _policy(self, i: int) -> Policy:
        p = self._policies[i]
        if p is None:
            p, self._spare = (self._spare, None) if self._spare is not None else (make(self.name, self.agent), None)
            self._policies[i] = p
        return p

    def reset(self, seed: Sequence[int] | np.ndarray, mask: np.ndarray | None = None) -> None:
        rows = range(self.num_envs) if mask is None else np.flatnonzero(mask)
        for i in rows:
            self._policy(int(i)).reset(seed=int(seed[int(i)]))
            self._live[int(i)] = True

    def act(self, obs: np.ndarray, state: BatchWorldState, rows: np.ndarray | None = None) -> np.ndarray:
        """(B, 2) actions; only `rows` (default: every world reset so far) are computed, 0 elsewhere."""
        out = np.zeros((self.num_envs, 2), dtype=np.float32)
        todo = np.flatnonzero(self._live) if rows is None else rows
        for i in todo:
            out[i] = self._policy(int(i)).act(obs[i], state.world(int(i)))
        return out


def batch_policy(name: str, agent: str, num_envs: int) -> Any:
    """The batched form of policy `name` for `agent` (`make_batch` where it exists, else `ScalarLoop`)."""
    import vistrack.policies as policies

    make_batch = getattr(policies, "make_batch", None)
    if make_batch is None:
        return ScalarLoop(name, agent, num_envs)
    return make_batch(name, agent)


def is_vectorised(policy: Any) -> bool:
    """Whether a batched policy computes its rows together (not one scalar policy per world)."""
    return bool(getattr(policy, "vectorised", True))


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
        self.members = [batch_policy(n, agent, num_envs) for n in self.names]
        self.choice = np.zeros(num_envs, dtype=np.int64)
        self.seeds = np.zeros(num_envs, dtype=np.int64)

    @property
    def vectorised(self) -> bool:
        """Whether every member has a vectorised batched form."""
        return all(is_vectorised(m) for m in self.members)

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
            if isinstance(member, ScalarLoop):
                got = member.act(obs, state, np.flatnonzero(mine))
            else:
                got = np.asarray(member.act(obs, state), dtype=np.float32)
            out[mine] = got[mine]
        return out

    def drawn(self, i: int) -> str:
        """The name world i plays against in its current episode."""
        return self.names[int(self.choice[i])]
