"""Vectorised waypoint evader (`vistrack.policies.evaders.WaypointEvader` in every world).

Frame and units as in `vistrack.envs.batch.snapshot`. Memory per world: its path (the given
waypoints, or a seeded random cycle drawn at the episode's first step by the scalar
`random_path` with the world's generator, exactly as the scalar policy draws it) and the index
of the next waypoint. Following the path is array arithmetic over the worlds, the scalar
policy's float operations in its order, so the actions are the scalar ones bit for bit.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from vistrack.policies.batch.base import BatchPolicyBase, agent_index, headings_to_actions
from vistrack.policies.evaders import WaypointEvader, random_path

if TYPE_CHECKING:
    from vistrack.envs.batch.snapshot import BatchWorldState


class BatchWaypoints(BatchPolicyBase):
    """`WaypointEvader` in every world (see the module docstring)."""

    def __init__(self, proto: WaypointEvader, name: str) -> None:
        super().__init__(proto.agent, name)
        self._given = None if proto.waypoints is None else np.asarray(proto.waypoints, dtype=np.float64)
        self.n_random = int(proto.n_random)
        n = self.n_random if self._given is None else len(self._given)
        self.paths = np.zeros((0, n, 2))
        self.next = np.zeros(0, dtype=np.int64)

    def _start(self, rows: np.ndarray, seeds: list[int], state: BatchWorldState) -> None:
        b = state.num_envs
        if len(self.paths) != b:
            self.paths = np.zeros((b, self.paths.shape[1], 2))
            self.next = np.zeros(b, dtype=np.int64)
        k = agent_index(state, self.agent)
        for i, s in zip(rows, seeds, strict=True):
            if self._given is not None:
                self.paths[i] = self._given
            else:
                rng = np.random.default_rng(s)
                self.paths[i] = random_path(state.map, state.positions[i, k], self.n_random, rng,
                                            2.0 * float(state.radius))
        self.next[rows] = 0

    def _act(self, obs: np.ndarray | None, state: BatchWorldState, rows: np.ndarray) -> np.ndarray:
        k = agent_index(state, self.agent)
        e = state.positions[rows, k]
        step = float(state.max_speeds[k]) * float(state.dt)
        n = self.paths.shape[1]
        nxt = self.next[rows]
        d = self.paths[rows, nxt] - e
        dist = np.hypot(d[:, 0], d[:, 1])
        reached = dist <= max(step, 1e-9)
        nxt = np.where(reached, (nxt + 1) % n, nxt)
        on = reached & (dist <= 1e-9)
        if on.any():
            d[on] = self.paths[rows[on], nxt[on]] - e[on]
            dist[on] = np.hypot(d[on, 0], d[on, 1])
        self.next[rows] = nxt
        frac = np.minimum(1.0, dist / step) if step > 0 else np.ones(len(rows))
        return headings_to_actions(d, frac)
