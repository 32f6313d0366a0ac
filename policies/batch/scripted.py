"""Vectorised random, greedy and keep-distance policies (the scalar ones of `scripted`, `pursuers`).

Frame and units as in `vistrack.envs.batch.snapshot`. Each is built from a scalar prototype (its
parameters, already validated) and gives, world by world, the very float32 action the scalar
policy gives on `state.world(i)`: the same float64 operations in the same order, on arrays.

* `BatchRandom`: world i's generator is numpy's PCG64 seeded like the scalar policy's
  ``np.random.default_rng(seed)``, B of them stepped at once (`vistrack.envs.batch.rng`), so
  world i draws the scalar policy's numbers exactly.
* `BatchGreedy`: full speed at the nearest evader.
* `BatchKeepDistance`: along the line of sight towards or away from the nearest evader, at the
  speed fraction min(1, |gap| / (v_p dt)).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from vistrack.envs.batch.rng import PCG64Streams
from vistrack.policies.batch.base import BatchPolicyBase, agent_index, headings_to_actions, nearest, pick
from vistrack.policies.pursuers import KeepDistancePursuer
from vistrack.policies.scripted import GreedyPursuer, RandomPolicy

if TYPE_CHECKING:
    from vistrack.envs.batch.snapshot import BatchWorldState

_LOW, _HIGH = np.array([-1.0, -1.0]), np.array([1.0, 1.0])


class BatchRandom(BatchPolicyBase):
    """`RandomPolicy` in every world, each with its own PCG64 stream."""

    def __init__(self, proto: RandomPolicy, name: str) -> None:
        super().__init__(proto.agent, name)
        self._streams = PCG64Streams([])

    def _start(self, rows: np.ndarray, seeds: list[int], state: BatchWorldState) -> None:
        b = state.num_envs
        if len(self._streams) != b:
            self._streams = PCG64Streams([0] * b)
        fresh = PCG64Streams(seeds)
        for attr in ("hi", "lo", "inc_hi", "inc_lo"):
            getattr(self._streams, attr)[rows] = getattr(fresh, attr)

    def _act(self, obs: np.ndarray | None, state: BatchWorldState, rows: np.ndarray) -> np.ndarray:
        return self._streams.uniform(rows, _LOW, _HIGH).astype(np.float32)


class BatchGreedy(BatchPolicyBase):
    """`GreedyPursuer` in every world."""

    def __init__(self, proto: GreedyPursuer, name: str) -> None:
        super().__init__(proto.agent, name)

    def _act(self, obs: np.ndarray | None, state: BatchWorldState, rows: np.ndarray) -> np.ndarray:
        pos = state.positions[rows]
        me = pos[:, agent_index(state, self.agent)]
        target = pick(pos, nearest(pos, me, state.evaders, state.in_play[rows]))
        return headings_to_actions(target - me)


class BatchKeepDistance(BatchPolicyBase):
    """`KeepDistancePursuer` in every world."""

    def __init__(self, proto: KeepDistancePursuer, name: str) -> None:
        super().__init__(proto.agent, name)
        self.distance = float(proto.distance)

    def _act(self, obs: np.ndarray | None, state: BatchWorldState, rows: np.ndarray) -> np.ndarray:
        k = agent_index(state, self.agent)
        pos = state.positions[rows]
        me = pos[:, k]
        d = pick(pos, nearest(pos, me, state.evaders, state.in_play[rows])) - me
        gap = np.hypot(d[:, 0], d[:, 1]) - self.distance
        step = float(state.max_speeds[k]) * float(state.dt)
        frac = np.minimum(1.0, np.abs(gap) / step) if step > 0 else np.ones(len(rows))
        return headings_to_actions(np.sign(gap)[:, None] * d, frac)
