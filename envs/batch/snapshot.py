"""`BatchWorldState`: the exact state of B worlds at one step (arrays with a leading world axis).

Frame and units as in `vistrack.envs.state` (m, s). Agent axis: the env's `agents` order
(``pursuer_0..n-1`` then ``evader_0..m-1``); the role masks say which agent is which. With
several evaders (issue #14) `escaped` says which have left each world's episode: their bodies
stay in `positions` (velocity 0) and their LOS rows and columns are False.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vistrack.envs.state import TrackingMap, WorldState


@dataclass(frozen=True, eq=False)
class BatchWorldState:
    """Exact state of every world of a `BatchTrackingEnv` (a snapshot: arrays are copies).

    Batched policies and vectorised RL wrappers read this; `world(i)` is world i as the scalar
    env's `WorldState`, for scalar (privileged) policies.

    Attributes:
        map: the map, shared by every world.
        dt: control period in s.
        radius: agents' collision radius in m (line of sight runs between centres).
        agents: agent ids, in the order of the agent axis.
        pursuer_mask: (A,) bool, True for pursuers.
        evader_mask: (A,) bool, True for evaders.
        max_speeds: (A,) speed bound of each agent in m/s.
        positions: (B, A, 2) float64 positions in m.
        velocities: (B, A, 2) float64 realised velocities of the last step in m/s (0 at a start).
        los: (B, A, A) bool line-of-sight matrix (symmetric, True on the diagonal).
        step: (B,) int64 steps taken in each world's current episode.
        time: (B,) float64 elapsed episode time in s (step * dt).
        episode: (B,) int64 episodes each world has started since the last seeded reset (1 at
            the first one; auto-resets count).
        done: (B,) bool, worlds that finished and wait for a reset (only with autoreset=False).
        escaped: (B, m) bool, evader k has left world b's episode (hidden from every pursuer);
            None: none has (snapshots built without it).
    """

    map: TrackingMap
    dt: float
    radius: float
    agents: tuple[str, ...]
    pursuer_mask: np.ndarray
    evader_mask: np.ndarray
    max_speeds: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    los: np.ndarray
    step: np.ndarray
    time: np.ndarray
    episode: np.ndarray
    done: np.ndarray
    escaped: np.ndarray | None = None

    @property
    def num_envs(self) -> int:
        return len(self.positions)

    @property
    def pursuers(self) -> np.ndarray:
        """Indices of the pursuers on the agent axis."""
        return np.flatnonzero(self.pursuer_mask)

    @property
    def evaders(self) -> np.ndarray:
        """Indices of the evaders on the agent axis."""
        return np.flatnonzero(self.evader_mask)

    @property
    def in_play(self) -> np.ndarray:
        """(B, m) bool: evader k is still in world b's episode (not escaped)."""
        m = len(self.evaders)
        if self.escaped is None:
            return np.ones((self.num_envs, m), dtype=bool)
        return ~np.asarray(self.escaped, dtype=bool).reshape(self.num_envs, m)

    @property
    def visible(self) -> np.ndarray:
        """(B, P, M) bool: whether pursuer p sees evader m (the scalar state's `visible`)."""
        return self.los[:, self.pursuers][:, :, self.evaders]

    def world(self, i: int) -> WorldState:
        """World i as the scalar env's `WorldState` (with copies of its rows)."""
        if not -self.num_envs <= i < self.num_envs:
            raise IndexError(f"world {i} out of range for {self.num_envs} worlds")
        ids = self.agents
        evs = self.evaders
        inside = self.in_play[i]
        live = [int(e) for e, ok in zip(evs, inside, strict=True) if ok]
        los = self.los[i]
        if len(evs) == 1:
            visible = {ids[k]: bool(los[k, evs[0]]) for k in self.pursuers}
        else:  # the scalar team env: whether it sees at least one evader still in the episode
            visible = {ids[k]: bool(los[k, evs].any()) for k in self.pursuers}
        return WorldState(
            map=self.map, time=float(self.time[i]), dt=self.dt,
            positions={a: self.positions[i, k].copy() for k, a in enumerate(ids)},
            velocities={a: self.velocities[i, k].copy() for k, a in enumerate(ids)},
            max_speeds={a: float(self.max_speeds[k]) for k, a in enumerate(ids)},
            radius=self.radius, visible=visible,
            sees={(ids[k], ids[e]): bool(los[k, e]) for k in self.pursuers for e in live},
            escaped=frozenset(ids[int(e)] for e, ok in zip(evs, inside, strict=True) if not ok))
