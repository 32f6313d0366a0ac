"""Simple policies that need no planning: random motion and greedy chase.

All act through the shared `Policy` interface (see vistrack.policies.base).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from vistrack.envs.state import WorldState
from vistrack.policies.base import heading_to_action


@dataclass
class RandomPolicy:
    """Uniform random velocity commands in [-1, 1]^2 (seeded by `reset`)."""

    agent: str
    _rng: np.random.Generator = field(default_factory=lambda: np.random.default_rng(0), repr=False)

    def reset(self, seed: int | None = None) -> None:
        self._rng = np.random.default_rng(seed)

    def act(self, obs: np.ndarray, state: WorldState) -> np.ndarray:
        return self._rng.uniform(-1.0, 1.0, size=2).astype(np.float32)


@dataclass
class GreedyPursuer:
    """Moves straight at the (nearest) evader at full speed; stops when on top of it."""

    agent: str

    def reset(self, seed: int | None = None) -> None:
        return None

    def act(self, obs: np.ndarray, state: WorldState) -> np.ndarray:
        me = state.positions[self.agent]
        targets = [state.positions[e] for e in state.evaders]
        target = min(targets, key=lambda q: float(np.hypot(*(q - me))))
        return heading_to_action(target - me)
