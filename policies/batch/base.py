"""The batched policy interface: `BatchPolicy`, per-world seeds and episodes, shared helpers.

Frame, units and the agent axis as in `vistrack.envs.batch.snapshot` (world coordinates in m,
(B, A, 2) positions, agents in the env's order). A batched policy drives one agent in every
world of a `BatchTrackingEnv`: ``act(obs (B, d), state: BatchWorldState) -> (B, 2)`` float32.

Seeds and episodes (`WorldEpisodes`): ``reset(seed=s)`` makes world i the scalar policy reset
with seed ``s + i`` (the batch env's convention), ``seed=[s_0, ..., s_{B-1}]`` sets each, and
``seed=None`` draws fresh OS entropy. ``reset(mask=m)`` starts a new episode in the worlds where
the (B,) bool mask is True; world i's k-th episode since it was seeded gets the seed
``episode_seed(base_i, k)`` (k = 0: base_i itself). `act` also starts a new episode in a world
whose ``state.episode`` changed since it last acted there (so a forgotten mask cannot leave a
stale path behind); a mask followed by `act` starts the episode once.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np

if TYPE_CHECKING:
    from vistrack.envs.batch.snapshot import BatchWorldState

Seed = int | Sequence[int | None] | None


@runtime_checkable
class BatchPolicy(Protocol):
    """One agent's action in each of B worlds (see the module docstring)."""

    agent: str
    name: str
    vectorised: bool
    """False for the scalar-loop fallback (one scalar policy per world)."""

    def reset(self, seed: Seed = None, mask: np.ndarray | None = None) -> None:
        """Seed every world (no mask) or start new episodes in the worlds of `mask`."""
        ...

    def act(self, obs: np.ndarray, state: BatchWorldState) -> np.ndarray:
        """(B, 2) float32 actions in [-1, 1]^2 (zeros in worlds with ``state.done``)."""
        ...


def episode_seed(base: int, k: int) -> int:
    """The policy seed of a world's k-th episode (k = 0, 1, ...) after it was seeded with `base`.

    k = 0 is `base` itself (the scalar policy reset with the world's seed); later episodes get a
    64-bit seed hashed from (base, k) by numpy's SeedSequence, so they depend on nothing else.
    """
    if k == 0:
        return int(base)
    words = np.random.SeedSequence([int(base), int(k)]).generate_state(2, np.uint32)
    return int(words[0]) | (int(words[1]) << 32)


class WorldEpisodes:
    """Which worlds start an episode now, with which seed (the bookkeeping of every batched policy).

    `reset` records bases and pending starts; `starts(state)` (called by `act`) returns the worlds
    to (re)initialise before acting and their seeds, and remembers the episode each world is in.
    """

    def __init__(self) -> None:
        self.num_envs: int | None = None
        self._int_seed: int | None = None    # an int seed whose bases are s + i for any B
        self._base = np.zeros(0, dtype=object)
        self._count = np.zeros(0, dtype=np.int64)
        self._seen = np.zeros(0, dtype=np.int64)   # -1: not acted yet in this episode
        self._pending = np.zeros(0, dtype=bool)
        self.reset(None)

    def reset(self, seed: Seed = None, mask: np.ndarray | None = None) -> None:
        if mask is None:
            self._seed_all(seed)
            return
        m = np.asarray(mask)
        if m.dtype != bool or m.ndim != 1:
            raise ValueError(f"mask must be a (B,) bool array, got {m.dtype} {m.shape}")
        if self.num_envs is None:
            self._size(len(m))
        if len(m) != self.num_envs:
            raise ValueError(f"mask has {len(m)} worlds, the policy plays {self.num_envs}")
        rows = np.flatnonzero(m)
        if seed is not None:
            self._base[rows] = self._bases(seed, len(m))[rows]
            self._count[rows] = -1
        self._count[rows] += 1
        self._pending[rows] = True
        self._seen[rows] = -1

    def _seed_all(self, seed: Seed) -> None:
        self.num_envs = None
        if seed is None:
            self._int_seed = int(np.random.SeedSequence().entropy)  # type: ignore[arg-type]
        elif isinstance(seed, int | np.integer) and not isinstance(seed, bool):
            if seed < 0:
                raise ValueError(f"seed must be >= 0, got {seed}")
            self._int_seed = int(seed)
        else:
            bases = self._bases(seed, None)
            self._int_seed = None
            self._size(len(bases))
            self._base[:] = bases

    def _bases(self, seed: Seed, b: int | None) -> np.ndarray:
        if isinstance(seed, int | np.integer) and not isinstance(seed, bool):
            if seed < 0:
                raise ValueError(f"seed must be >= 0, got {seed}")
            assert b is not None
            return np.array([int(seed) + i for i in range(b)], dtype=object)
        seeds = list(seed)  # type: ignore[arg-type]
        if (b is not None and len(seeds) != b) or not all(
                s is None or (isinstance(s, int | np.integer) and not isinstance(s, bool) and s >= 0)
                for s in seeds):
            raise ValueError(f"seed must be an int >= 0 or {b if b is not None else 'B'} of them "
                             f"(None for fresh entropy), got {seed!r}")
        return np.array([int(np.random.SeedSequence().entropy) if s is None else int(s)  # type: ignore[arg-type]
                         for s in seeds], dtype=object)

    def _size(self, b: int) -> None:
        self.num_envs = b
        start = self._int_seed if self._int_seed is not None else 0
        self._base = np.array([start + i for i in range(b)], dtype=object)
        self._count = np.zeros(b, dtype=np.int64)
        self._seen = np.full(b, -1, dtype=np.int64)
        self._pending = np.ones(b, dtype=bool)

    def starts(self, state: BatchWorldState) -> tuple[np.ndarray, list[int]]:
        """Worlds that start an episode at this `act` (pending, or whose env episode changed),
        and their seeds; marks them as acted in their current episode."""
        b = state.num_envs
        if self.num_envs is None:
            self._size(b)
        elif b != self.num_envs:
            raise ValueError(f"the state has {b} worlds, the policy plays {self.num_envs} "
                             "(reset it with an int seed to change the number of worlds)")
        episode = np.asarray(state.episode, dtype=np.int64)
        changed = (self._seen >= 0) & (episode != self._seen) & ~self._pending
        self._count[changed] += 1
        rows = np.flatnonzero(self._pending | changed)
        self._pending[rows] = False
        self._seen[:] = episode
        return rows, [episode_seed(int(self._base[i]), int(self._count[i])) for i in rows]


def agent_index(state: BatchWorldState, agent: str) -> int:
    """Position of `agent` on the state's agent axis (a clear error if it is not in the game)."""
    try:
        return state.agents.index(agent)
    except ValueError:
        raise ValueError(f"policy for {agent!r}, but the batch has agents {list(state.agents)}") from None


def nearest(pos: np.ndarray, me: np.ndarray, of: np.ndarray, inside: np.ndarray | None = None) -> np.ndarray:
    """(R,) agent index of the agent among `of` (indices) nearest to `me` (R, 2) in positions
    `pos` (R, A, 2), ties to the first in agent order (as the scalar policies' ``min`` over ids);
    `inside` (R, len(of)) bool: only those candidates (the evaders still in play, ``state.in_play``:
    the scalar `WorldState.evaders` leaves out the evaders that left)."""
    if len(of) == 1:
        return np.full(len(me), int(of[0]), dtype=np.int64)
    d = pos[:, of] - me[:, None]
    dist = np.hypot(d[..., 0], d[..., 1])
    if inside is not None:
        dist = np.where(inside, dist, np.inf)
    return np.asarray(of)[np.argmin(dist, axis=1)]


def pick(pos: np.ndarray, index: np.ndarray) -> np.ndarray:
    """(R, 2) positions of agent index[r] in row r of `pos` (R, A, 2)."""
    return pos[np.arange(len(pos)), index]


def headings_to_actions(h: np.ndarray, speed_fraction: np.ndarray | float = 1.0) -> np.ndarray:
    """`vistrack.policies.base.heading_to_action` row by row, with the same float operations."""
    h = np.asarray(h, dtype=np.float64)
    n = np.hypot(h[:, 0], h[:, 1])
    ok = np.isfinite(n) & (n != 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        a = h / np.where(ok, n, 1.0)[:, None] * np.asarray(speed_fraction, dtype=np.float64).reshape(-1, 1)
    return np.where(ok[:, None], a, 0.0).astype(np.float32)


class BatchPolicyBase:
    """The skeleton of a vectorised policy: seeds and episodes, frozen worlds, the obs check.

    Subclasses implement `_act(obs, state, rows) -> (len(rows), 2)` for the live worlds `rows`
    and, if they keep memory, `_start(rows, seeds, state)` for the worlds that begin an episode.
    """

    vectorised = True

    def __init__(self, agent: str, name: str) -> None:
        self.agent = agent
        self.name = name
        self._episodes = WorldEpisodes()

    def reset(self, seed: Seed = None, mask: np.ndarray | None = None) -> None:
        self._episodes.reset(seed, mask)

    def act(self, obs: np.ndarray | None, state: BatchWorldState) -> np.ndarray:
        b = state.num_envs
        if obs is not None and np.shape(obs)[:1] != (b,):
            raise ValueError(f"{self.name} for {self.agent}: obs must have {b} rows (one per world), "
                             f"got shape {np.shape(obs)}")
        starts, seeds = self._episodes.starts(state)
        if len(starts):
            self._start(starts, seeds, state)
        out = np.zeros((b, 2), dtype=np.float32)
        rows = np.flatnonzero(~np.asarray(state.done, dtype=bool))
        if len(rows):
            out[rows] = self._act(obs, state, rows)
        return out

    def _start(self, rows: np.ndarray, seeds: list[int], state: BatchWorldState) -> None:
        return None

    def _act(self, obs: np.ndarray | None, state: BatchWorldState, rows: np.ndarray) -> np.ndarray:
        raise NotImplementedError
