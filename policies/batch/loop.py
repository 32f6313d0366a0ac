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
from vistrack.policies.batch.base import BatchPolicyBase, Seed
from vistrack.policies.corner_pursuer import exact_corner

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


class CornerMapFallback(BatchPolicyBase):
    """A vectorised policy that hands the corner map to a `ScalarLoop` of its scalar prototype.

    On the corner map (`exact_corner(state.map)` is not None) the corner pursuer follows the exact
    scalar solver's per-world plans (`CornerSolution` trajectories), which have no array form;
    elsewhere the subclass's `_act` runs. ``vectorised`` says which of the two the last `act` used.
    """

    def __init__(self, proto: Policy, name: str) -> None:
        super().__init__(proto.agent, name)
        self._loop = ScalarLoop(proto, name)

    def reset(self, seed: Seed = None, mask: np.ndarray | None = None) -> None:
        super().reset(seed, mask)
        self._loop.reset(seed, mask)

    def act(self, obs: np.ndarray | None, state: BatchWorldState) -> np.ndarray:
        self.vectorised = exact_corner(state.map) is None
        if not self.vectorised:
            return self._loop.act(obs, state)
        return super().act(obs, state)
