"""The scalar-loop fallback: one scalar policy per world, for every policy without a batched form.

World i gets its own copy of the scalar policy (deep copies of a fresh prototype, so a learned
model is loaded once), reset with world i's episode seeds (`vistrack.policies.batch.base`) and
asked ``act(obs[i], state.world(i))`` for each live world. It is exactly the scalar policy, at
the scalar cost (plus ~20 µs per world to build its `WorldState`).
"""

from __future__ import annotations

import copy
from typing import TYPE_CHECKING

import numpy as np

from vistrack.policies.base import Policy
from vistrack.policies.batch.base import BatchPolicyBase

if TYPE_CHECKING:
    from vistrack.envs.batch.snapshot import BatchWorldState


class ScalarLoop(BatchPolicyBase):
    """B copies of a scalar `Policy`, one per world (see the module docstring).

    Args:
        proto: a fresh scalar policy (never reset or acted); copied for every world.
        name: the policy's registry name (for messages).
    """

    vectorised = False

    def __init__(self, proto: Policy, name: str) -> None:
        super().__init__(proto.agent, name)
        self._proto = proto
        self.policies: list[Policy] = []

    def _start(self, rows: np.ndarray, seeds: list[int], state: BatchWorldState) -> None:
        b = state.num_envs
        if len(self.policies) != b:
            self.policies = [copy.deepcopy(self._proto) for _ in range(b)]
        for i, s in zip(rows, seeds, strict=True):
            self.policies[int(i)].reset(s)

    def _act(self, obs: np.ndarray | None, state: BatchWorldState, rows: np.ndarray) -> np.ndarray:
        out = np.empty((len(rows), 2), dtype=np.float32)
        for r, i in enumerate(rows):
            o = None if obs is None else obs[i]
            out[r] = self.policies[int(i)].act(o, state.world(int(i)))  # type: ignore[arg-type]
        return out
