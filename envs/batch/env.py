"""`BatchTrackingEnv`: B worlds of the tracking game on one map, stepped as arrays.

Same game, arguments, observations, rewards and termination as the scalar PettingZoo env
(`vistrack.envs.tracking`, its doc page); the scalar env is the reference, and the differential
tests (`tests/envs/test_batch_differential.py`) check that world i of a batch is, to the last
bit for positions and exactly for sight, rewards and episode ends, the scalar env run from the
same start with the same actions.

    from vistrack.envs import BatchTrackingEnv
    env = BatchTrackingEnv(1024, map="pillars")            # any TrackingEnv keyword argument
    obs, infos = env.reset(seed=0)                         # obs[agent]: float32 (B, obs_dim)
    obs, rew, term, trunc, infos = env.step({a: actions[a] for a in env.agents})  # (B, 2) each
    state = env.world_state()                              # BatchWorldState; state.world(i)

## Arrays
Actions `actions[agent]`: (B, 2) (or a (2,) action for every world), clipped to the unit disc and
scaled by the agent's speed exactly as in the scalar env; NaN/inf or a wrong shape raises a
ValueError naming the agent and the world; huge finite actions are clipped like any other.
Returns `obs[agent]` float32 (B, D) in the scalar layout, `rewards[agent]` float64 (B,),
`terminations[agent]` / `truncations[agent]` bool (B,) (the same for every agent of a world).
Every array returned is new, the caller's to keep (no buffer is reused by the next step); within
one call `obs[agent]` are views of one (B, A, D) array, and arrays equal for every agent
(terminations, truncations, the infos' "time", "winner", "broke_at", "final_positions") are one
array shared by the agents' entries: copy before writing into one of them.

## Auto-reset (default, Gymnasium's "same-step" mode)
A world whose episode ends in a step is reset in that same step: the returned observation row is
the new episode's first, the reward and termination/truncation flags are the finished step's,
and the infos carry what was lost: `infos[agent]["final_obs"]` (B, D) and
`infos[agent]["final_positions"]` (B, A, 2), valid in the rows where `infos[agent]["_final"]`
is True. With `autoreset=False` a finished world freezes instead: its actions are ignored (and
not checked), it reports reward 0 and its final flags again every step, until
`reset(options={"reset_mask": mask})` (or a plain `reset()`) starts it anew.

## Infos (per agent, arrays over worlds)
"visible" (B,) bool (a pursuer: it sees the evader; the evader: some pursuer sees it), "time"
(B,) s, "winner" (B,) int8 (0 running, `WINNER_PURSUER` = 1 truncated, `WINNER_EVADER` = 2
terminated), "broke_at" (B, 2) the evader's position where sight broke this step (NaN elsewhere);
after a step also "final_obs", "final_positions" and "_final" (above).

## Several evaders (`n_evaders` = m > 1)
The scalar team game, per world (`vistrack.envs.batch.team`): evader k leaves the step no pursuer
sees it; its rows stay (body at rest, unseen, actions ignored and not checked, reward 0,
`terminations[evader_k]` True until the episode ends), the pursuers share the team reward, and the
episode ends when every evader has left or at `max_cycles`. Infos add "tracked_times" (B, m) and
"escaped" (B, m); `world_state().escaped` (B, m) and `.world(i)` is the scalar team `WorldState`.

## Seeding (per-world streams)
`reset(seed=s)` gives world i the stream of `np.random.PCG64(s + i)` (Gymnasium's vector-env
convention; a sequence of B seeds sets them one by one): world i draws exactly the starts that
`TrackingEnv(...).reset(seed=s + i)` draws, and on each auto-reset exactly those of the scalar
env's next `reset()`, whatever the number of worlds and whenever the others reset
(`vistrack.envs.batch.rng`). `seed=None` keeps the streams (fresh OS entropy on the first reset).
`options={"pursuer_0": (B, 2), "evader_0": (B, 2)}` places agents in every world ("pursuer" and
"evader" work as in the scalar env; a (2,) pair places it everywhere); the other agents are drawn,
seeing the evader. A position that overlaps an obstacle or leaves the bounds, or placed positions
that do not see each other, raise a ValueError naming the world.
`options={"max_cycles": m}` (an int >= 1 or (B,) ints) sets the horizon of the worlds this reset
starts (the others keep theirs; the config's `max_cycles` until set): world i is truncated after
``m[i]`` steps and observes its elapsed fraction as ``step / m[i]``, exactly the scalar env built
with ``max_cycles=m[i]``. It stays with the world through auto-resets until a reset sets another.

## Speed
No Python loop runs over worlds in `step`: the action clipping, motion, sight, the episode
bookkeeping and the observations are compiled numba kernels over all worlds' agents
(`vistrack.envs.batch.commands`, `.motion`, `.sight`, `.outcome`, `.observe`; one thread,
compiled without numba's reference counting, scratch preallocated), the rest is numpy on
(B, A, ...) arrays (where a step's time goes: docs/batch.md, `scripts/profile_batch.py`). On big maps the kernels query uniform grids (sight, range scans,
nearest corners, the broad phase; `vistrack.envs.spatial`), with the same answers. The exceptions
are a callable `reward` (called once per world with its `WorldState`, unless it has
``batched = True``: then once with the `BatchWorldState` and the (B,) flags) and the exact
fallback of sight for rows whose float signs are uncertain.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, cast

import numpy as np
from gymnasium import spaces

from vistrack.envs.batch.commands import commands
from vistrack.envs.batch.motion import MotionKernel
from vistrack.envs.batch.observe import BatchObserver
from vistrack.envs.batch.outcome import REWARD_CALLABLE, REWARD_CODES, outcome
from vistrack.envs.batch.placement import Placer
from vistrack.envs.batch.rng import PCG64Streams
from vistrack.envs.batch.sight import SightKernel
from vistrack.envs.batch.snapshot import BatchWorldState
from vistrack.envs.batch.team import TeamBook, team_winner
from vistrack.envs.config import ConfigError, EnvConfig
from vistrack.envs.params import MAX_MAGNITUDE
from vistrack.envs.tracking import TrackingEnv


class BatchTrackingEnv:
    """B worlds of the tracking game (the module docstring is its doc page).

    Args:
        num_envs: number of worlds B.
        config: an `EnvConfig` (default: the defaults).
        autoreset: reset finished worlds in the step they end (True) or freeze them (False).
        **overrides: `EnvConfig` fields, as for `TrackingEnv` (a mistyped name raises).
    """

    metadata = {"name": "tracking_batch_v0", "autoreset_mode": "same-step"}

    def __init__(self, num_envs: int, config: EnvConfig | None = None, *, autoreset: bool = True,
                 **overrides: Any) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, int | np.integer) or num_envs < 1:
            raise ConfigError(f"num_envs must be an int >= 1, got {num_envs!r}")
        self._scalar = TrackingEnv(config, **overrides)   # the reference: config, map, spaces
        self.config = self._scalar.config
        self.map = self._scalar.map
        self.num_envs = b = int(num_envs)
        self.autoreset = bool(autoreset)
        self.possible_agents = list(self._scalar.possible_agents)
        self.agents = list(self.possible_agents)
        n, m = self.config.n_pursuers, self.config.n_evaders
        self._n, self._m = n, m
        a_count = len(self.possible_agents)
        self.pursuer_mask = np.arange(a_count) < n
        self.evader_mask = ~self.pursuer_mask
        world = self._scalar._world
        self._max_speeds = world.max_speeds.copy()
        reward = self.config.reward
        self._reward_code = REWARD_CODES[reward] if isinstance(reward, str) else REWARD_CALLABLE
        self._motion = MotionKernel(world)
        self._sight = SightKernel(self.map.occluders)
        self._observer = BatchObserver(self._scalar._observer, self.config.n_rays)
        self._placer = Placer(world, self.map, n, self._motion, self._sight, m)
        self._pairs = [(i, j) for i in range(a_count) for j in range(i + 1, a_count)]
        self._pi = np.array([i for i, _ in self._pairs], dtype=np.int64)
        self._pj = np.array([j for _, j in self._pairs], dtype=np.int64)
        self._all_worlds = np.arange(b)
        self._all_rows = np.arange(b * a_count)
        self.pos = np.zeros((b, a_count, 2))
        self.vel = np.zeros((b, a_count, 2))
        self.los = np.ones((b, a_count, a_count), dtype=bool)
        self.steps = np.zeros(b, dtype=np.int64)
        self._cycles = np.full(b, self.config.max_cycles, dtype=np.int64)  # per-world horizon (steps)
        self.episode = np.zeros(b, dtype=np.int64)
        self.done = np.zeros(b, dtype=bool)
        self._last_term = np.zeros(b, dtype=bool)
        self._last_trunc = np.zeros(b, dtype=bool)
        self._streams: PCG64Streams | None = None
        self._team = TeamBook(b, n, m) if m > 1 else None
        self._last_flags = (np.zeros((b, a_count), dtype=bool), np.zeros((b, a_count), dtype=bool))

    # ------------------------------------------------------------ spaces

    def observation_space(self, agent: str) -> spaces.Box:
        """One world's observation space of `agent` (rows of `obs[agent]` lie in it)."""
        return self._scalar.observation_space(agent)

    def action_space(self, agent: str) -> spaces.Box:
        """One world's action space of `agent`."""
        return self._scalar.action_space(agent)

    def observation_layout(self, agent: str) -> list[tuple[str, int]]:
        return self._scalar.observation_layout(agent)

    @property
    def max_cycles(self) -> int:
        return self.config.max_cycles

    @property
    def world_max_cycles(self) -> np.ndarray:
        """(B,) each world's horizon in steps (a copy; set by ``reset(options={"max_cycles": ...})``)."""
        return self._cycles.copy()

    # ------------------------------------------------------------ reset

    def reset(self, seed: int | Sequence[int] | None = None, options: Mapping[str, Any] | None = None
              ) -> tuple[dict[str, np.ndarray], dict[str, dict[str, np.ndarray]]]:
        b = self.num_envs
        if seed is not None or self._streams is None:
            self._streams = PCG64Streams(self._seeds(seed))
            self.episode[:] = 0
        placed, mask = self._parse_options(options)
        rows = np.flatnonzero(mask)
        if options and "max_cycles" in options:
            self._cycles[rows] = self._horizons(options["max_cycles"])[rows]
        self._start(rows, placed)
        obs = self._observer.observe(self.pos, self.vel, self.los, self.steps / self._cycles)
        if self._team is not None:
            none = np.zeros(b, dtype=bool)
            infos = self._team.infos(self.possible_agents, self.los, self.steps * self.config.dt, self.config.dt,
                                     team_winner(none, none), none)
        else:
            infos = self._infos(np.zeros(b, dtype=bool), np.zeros(b, dtype=np.int8), np.full((b, 2), np.nan))
        return self._split(obs), infos

    def _seeds(self, seed: int | Sequence[int] | None) -> list[int | None]:
        b = self.num_envs
        if seed is None:
            return [None] * b
        if isinstance(seed, int | np.integer) and not isinstance(seed, bool):
            if seed < 0:
                raise ValueError(f"seed must be >= 0, got {seed}")
            return [int(seed) + i for i in range(b)]
        seeds = list(cast(Sequence[int], seed))
        if len(seeds) != b or not all(isinstance(s, int | np.integer) and not isinstance(s, bool)
                                      and s >= 0 for s in seeds):
            raise ValueError(f"seed must be an int >= 0 or {b} of them, got {seed!r}")
        return [int(s) for s in seeds]

    def _horizons(self, value: Any) -> np.ndarray:
        """options["max_cycles"] as (B,) int64, checked (an int >= 1 or B of them)."""
        b = self.num_envs
        m = np.asarray(value)
        if m.ndim == 0:
            m = np.broadcast_to(m, (b,))
        if m.shape != (b,) or not (np.issubdtype(m.dtype, np.integer) and m.dtype != bool):
            raise ValueError(f"options['max_cycles'] must be an int >= 1 or ({b},) ints, got {value!r}")
        bad = np.flatnonzero(m < 1)
        if len(bad):
            raise ValueError(f"options['max_cycles'] in world {bad[0]} must be >= 1, got {int(m[bad[0]])}")
        return m.astype(np.int64)

    def _parse_options(self, options: Mapping[str, Any] | None) -> tuple[dict[int, np.ndarray], np.ndarray]:
        b = self.num_envs
        mask = np.ones(b, dtype=bool)
        placed: dict[int, np.ndarray] = {}
        if not options:
            return placed, mask
        if not isinstance(options, Mapping):
            raise ValueError(f"options must be a dict, got {type(options).__name__}")
        if "reset_mask" in options:
            m = np.asarray(options["reset_mask"])
            if m.shape != (b,) or m.dtype != bool:
                raise ValueError(f"options['reset_mask'] must be a ({b},) bool array, got {m.dtype} {m.shape}")
            mask = m.copy()
        names = {"pursuer": 0, "evader": self._n, **{a: i for i, a in enumerate(self.possible_agents)}}
        for key, value in options.items():
            if key not in names:
                continue  # unrelated options, as in the scalar env
            try:
                p = np.asarray(value, dtype=np.float64)
            except (TypeError, ValueError):
                raise ValueError(f"options[{key!r}] must be ({b}, 2) positions, got {value!r}") from None
            if p.shape == (2,):
                p = np.broadcast_to(p, (b, 2))
            if p.shape != (b, 2):
                raise ValueError(f"options[{key!r}] must have shape ({b}, 2) or (2,), got {p.shape}")
            bad = np.flatnonzero(~np.isfinite(p).all(axis=1) & mask)
            if len(bad):
                raise ValueError(f"options[{key!r}] in world {bad[0]} is not a finite (x, y) pair: {p[bad[0]].tolist()}")
            bad = np.flatnonzero((np.abs(p) > MAX_MAGNITUDE).any(axis=1) & mask)
            if len(bad):
                raise ValueError(f"options[{key!r}] in world {bad[0]} must be at most {MAX_MAGNITUDE:g} m in "
                                 f"magnitude, got {p[bad[0]].tolist()}")
            if names[key] in placed:
                raise ValueError(f"options place {self.possible_agents[names[key]]} twice")
            rows = np.flatnonzero(mask)
            bad = rows[~self._motion.free_mask(p[rows])]
            if len(bad):
                raise ValueError(f"options[{key!r}] in world {bad[0]} = {tuple(p[bad[0]].tolist())} overlaps "
                                 f"an obstacle or a wall (the agent disc of radius {self.config.radius} m must be free)")
            placed[names[key]] = np.array(p)
        return placed, mask

    def reset_to(self, positions: np.ndarray, rows: np.ndarray | None = None
                 ) -> dict[str, np.ndarray]:
        """New episodes in worlds `rows` (default: all) that start exactly at `positions`
        ((len(rows), A, 2), agents in `possible_agents` order), at rest, step 0: a copy of a
        state met in another env (a planner's rollout start). Unlike the placement options of
        `reset`, the agents need not see each other (a mid-episode state); every disc must be
        free, and every evader starts in play. Returns the observations (as `reset`'s)."""
        if self._streams is None:
            raise RuntimeError("reset_to() before reset(): call reset() first")
        rows = self._all_worlds if rows is None else np.asarray(rows, dtype=np.int64).ravel()
        a_count = len(self.possible_agents)
        pos = np.asarray(positions, dtype=np.float64)
        if pos.shape != (len(rows), a_count, 2):
            raise ValueError(f"reset_to: positions must have shape ({len(rows)}, {a_count}, 2), got {pos.shape}")
        if len(rows) and (rows.min() < 0 or rows.max() >= self.num_envs):
            raise ValueError(f"reset_to: rows must lie in [0, {self.num_envs}), got {rows.min()}..{rows.max()}")
        nan = np.argwhere(~np.isfinite(pos).all(axis=2))
        if len(nan):
            raise ValueError(f"reset_to: world {rows[nan[0][0]]}, {self.possible_agents[nan[0][1]]} is not a finite "
                             f"(x, y) pair: {pos[tuple(nan[0])].tolist()}")
        far = np.argwhere((np.abs(pos) > MAX_MAGNITUDE).any(axis=2))
        if len(far):
            raise ValueError(f"reset_to: world {rows[far[0][0]]}, {self.possible_agents[far[0][1]]} must be at most "
                             f"{MAX_MAGNITUDE:g} m in each coordinate, got {pos[tuple(far[0])].tolist()}")
        for k, agent in enumerate(self.possible_agents):
            bad = np.flatnonzero(~self._motion.free_mask(np.ascontiguousarray(pos[:, k])))
            if len(bad):
                raise ValueError(f"reset_to: world {rows[bad[0]]}, {agent} at {tuple(pos[bad[0], k].tolist())} "
                                 f"overlaps an obstacle or a wall (radius {self.config.radius} m)")
        self.pos[rows] = pos
        self._begin(rows)
        return self._split(self._observer.observe(self.pos, self.vel, self.los, self.steps / self._cycles))

    def _start(self, rows: np.ndarray, placed: dict[int, np.ndarray]) -> None:
        """New episodes in worlds `rows`: starts drawn from their streams (or placed)."""
        if not len(rows):
            return
        assert self._streams is not None
        self.pos[rows] = self._placer.place(rows, self._streams, placed, self.possible_agents)
        self._begin(rows)

    def _begin(self, rows: np.ndarray) -> None:
        """The bookkeeping of new episodes in worlds `rows` whose positions are set."""
        self.vel[rows] = 0.0
        self.steps[rows] = 0
        self.episode[rows] += 1
        self.done[rows] = False
        self._last_term[rows] = False
        self._last_trunc[rows] = False
        self._sight.fill_los(self.pos, rows, self._pi, self._pj, self.los)
        if self._team is not None:
            self._team.start(rows)
            self._last_flags[0][rows] = False
            self._last_flags[1][rows] = False

    # ------------------------------------------------------------ step

    def step(self, actions: Mapping[str, Any]) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray],
                                                       dict[str, np.ndarray], dict[str, np.ndarray],
                                                       dict[str, dict[str, np.ndarray]]]:
        if self._streams is None:
            raise RuntimeError("step() before reset(): call reset() first")
        if self._team is not None:
            return self._team_step(actions)
        b, a_count, n = self.num_envs, len(self.possible_agents), self._n
        active = ~self.done
        cmd = self._commands(actions, active)
        if self.autoreset or not self.done.any():
            rows, live = self._all_rows, self._all_worlds
        else:
            live = np.flatnonzero(active)
            rows = (live[:, None] * a_count + np.arange(a_count)).ravel()
        self._motion.move(self.pos.reshape(-1, 2), cmd.reshape(-1, 2), rows, self.vel.reshape(-1, 2))
        self._sight.fill_los(self.pos, live, self._pi, self._pj, self.los)
        terminated, truncated, ended = (np.empty(b, dtype=bool) for _ in range(3))
        winner, broke_at = np.empty(b, dtype=np.int8), np.empty((b, 2))
        visible, r = np.empty((a_count, b), dtype=bool), np.empty(b)
        elapsed, t = np.empty(b), np.empty(b)
        outcome(self.los, n, active, self.steps, self._cycles, self.pos, self.config.dt, self._reward_code,
                terminated, truncated, ended, winner, broke_at, visible, r, elapsed, t)
        if self._reward_code == REWARD_CALLABLE:
            rewards = self._rewards(terminated, truncated, active)
        else:
            rewards = {a: (r if k < n else -r) for k, a in enumerate(self.possible_agents)}
        obs = self._observer.observe(self.pos, self.vel, self.los, elapsed)
        infos = {a: {"visible": visible[k], "time": t, "winner": winner, "broke_at": broke_at}
                 for k, a in enumerate(self.possible_agents)}
        if self.autoreset:
            self._autoreset(ended, obs, infos)
        else:
            self._last_term |= terminated
            self._last_trunc |= truncated
            terminated, truncated = self._last_term.copy(), self._last_trunc.copy()
            self.done |= ended
            for a in self.possible_agents:
                infos[a].update(_final=ended)
        terms = {a: terminated for a in self.possible_agents}
        truncs = {a: truncated for a in self.possible_agents}
        return self._split(obs), rewards, terms, truncs, infos

    def _autoreset(self, ended: np.ndarray, obs: np.ndarray, infos: dict[str, dict[str, np.ndarray]]) -> None:
        """Same-step auto-reset of the worlds that `ended`: `obs` rows replaced by the new
        episodes' first, the finished ones kept in the infos."""
        final = np.flatnonzero(ended)
        final_obs = np.zeros_like(obs)
        final_obs[final] = obs[final]
        final_pos = np.zeros_like(self.pos)
        final_pos[final] = self.pos[final]
        self._start(final, {})
        if len(final):
            obs[final] = self._observer.observe(self.pos[final], self.vel[final], self.los[final],
                                                self.steps[final] / self._cycles[final])
        for k, a in enumerate(self.possible_agents):
            infos[a].update(final_obs=final_obs[:, k], final_positions=final_pos, _final=ended)

    def _team_step(self, actions: Mapping[str, Any]) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray],
                                                              dict[str, np.ndarray], dict[str, np.ndarray],
                                                              dict[str, dict[str, np.ndarray]]]:
        """`step` with several evaders (the rules: `vistrack.envs.batch.team`)."""
        cfg, team = self.config, self._team
        assert team is not None
        a_count, ids = len(self.possible_agents), self.possible_agents
        active = ~self.done
        cmd = self._commands(actions, active, team.live(active))
        rows = (np.flatnonzero(active)[:, None] * a_count + np.arange(a_count)).ravel()
        self._motion.move(self.pos.reshape(-1, 2), cmd.reshape(-1, 2), rows, self.vel.reshape(-1, 2))
        self.steps[active] += 1
        live = np.flatnonzero(active)
        self._sight.fill_los(self.pos, live, self._pi, self._pj, self.los)
        gone, tracked = team.after_move(live, self.pos, self.vel, self.los)
        all_gone = active & team.escaped.all(axis=1)
        truncated = active & ~all_gone & (self.steps >= self._cycles)
        rewards = self._team_rewards(gone, tracked, all_gone, truncated, active)
        term, trunc = team.flags(all_gone, truncated)
        last_t, last_u = self._last_flags
        last_t[live], last_u[live] = term[live], trunc[live]
        term, trunc = last_t.copy(), last_u.copy()
        infos = team.infos(ids, self.los, self.steps * cfg.dt, cfg.dt, team_winner(all_gone, truncated), truncated)
        obs = self._observer.observe(self.pos, self.vel, self.los, self.steps / self._cycles)
        ended = all_gone | truncated
        if self.autoreset:
            self._autoreset(ended, obs, infos)
        else:
            self.done |= ended
            for a in ids:
                infos[a].update(_final=ended)
        terms = {a: term[:, k] for k, a in enumerate(ids)}
        truncs = {a: trunc[:, k] for k, a in enumerate(ids)}
        return self._split(obs), rewards, terms, truncs, infos

    def _team_rewards(self, gone: np.ndarray, tracked: np.ndarray, all_gone: np.ndarray, truncated: np.ndarray,
                      active: np.ndarray) -> dict[str, np.ndarray]:
        """Every agent's rewards of a team step (B,); a callable `reward` is called with
        terminated = every evader has left, as in the scalar env, and evaders that had left
        before the step get 0 (the scalar env has no entry for them)."""
        team, reward, n = self._team, self.config.reward, self._n
        assert team is not None
        ids = self.possible_agents
        if reward == "zero_sum" or reward == "sparse":
            per, shared = team.rewards(reward, self.config.dt, gone, tracked, truncated)
            return {a: (shared if k < n else per[:, k - n]) for k, a in enumerate(ids)}
        got = self._rewards(all_gone, truncated, active)
        left = team.escaped & ~gone
        return {a: (got[a] if k < n else np.where(left[:, k - n], 0.0, got[a])) for k, a in enumerate(ids)}

    def _commands(self, actions: Mapping[str, Any], active: np.ndarray, live: np.ndarray | None = None
                  ) -> np.ndarray:
        """(B, A, 2) velocity commands in m/s (`vistrack.envs.batch.commands`); `live` (B, A): the
        agents that act (default: every agent of the `active` worlds)."""
        return commands(actions, self.possible_agents, self._max_speeds, active, live)

    def _los(self, pos: np.ndarray) -> np.ndarray:
        """(R, A, A) LOS matrices of positions (R, A, 2) (`SightKernel.fill_los` into a new array;
        the tests' helpers build states with it)."""
        pos = np.ascontiguousarray(pos, dtype=np.float64)
        a_count = pos.shape[1]
        out = np.ones((len(pos), a_count, a_count), dtype=bool)
        self._sight.fill_los(pos, np.arange(len(pos)), self._pi, self._pj, out)
        return out

    def _rewards(self, terminated: np.ndarray, truncated: np.ndarray,
                 active: np.ndarray) -> dict[str, np.ndarray]:
        """A callable `reward`'s rewards (B,) per agent (the built-in ones are computed by `outcome`,
        or by the team book in a team step)."""
        reward = self.config.reward
        ids = self.possible_agents
        out = {a: np.zeros(self.num_envs) for a in ids}
        state = self.world_state()
        if getattr(reward, "batched", False):
            got = reward(state, terminated, truncated)
            for a in ids:
                out[a][:] = np.where(active, np.asarray(got.get(a, 0.0), dtype=np.float64), 0.0)
            return out
        for i in np.flatnonzero(active):  # a scalar callable: once per world (the slow path)
            got = reward(state.world(int(i)), bool(terminated[i]), bool(truncated[i]))
            for a in ids:
                out[a][i] = float(got.get(a, 0.0))
        return out

    def _infos(self, terminated: np.ndarray, winner: np.ndarray,
               broke_at: np.ndarray) -> dict[str, dict[str, np.ndarray]]:
        seen = self.los[:, self._n, :self._n]
        t = self.steps * self.config.dt
        out = {}
        for k, a in enumerate(self.possible_agents):
            visible = seen[:, k] if k < self._n else ~terminated & seen.any(axis=1)
            out[a] = {"visible": visible.copy(), "time": t, "winner": winner, "broke_at": broke_at}
        return out

    def _split(self, obs: np.ndarray) -> dict[str, np.ndarray]:
        return {a: obs[:, k] for k, a in enumerate(self.possible_agents)}

    # ------------------------------------------------------------ state

    def world_state(self) -> BatchWorldState:
        """The exact state of every world now (a snapshot with copied arrays)."""
        if self._streams is None:
            raise RuntimeError("world_state() before reset(): call reset() first")
        return BatchWorldState(
            map=self.map, dt=self.config.dt, radius=self.config.radius,
            agents=tuple(self.possible_agents), pursuer_mask=self.pursuer_mask.copy(),
            evader_mask=self.evader_mask.copy(), max_speeds=self._max_speeds.copy(),
            positions=self.pos.copy(), velocities=self.vel.copy(), los=self.los.copy(),
            step=self.steps.copy(), time=self.steps * self.config.dt, episode=self.episode.copy(),
            done=self.done.copy(), escaped=self._escaped())

    def _escaped(self) -> np.ndarray:
        """(B, m) bool: the evaders that have left each world's episode."""
        if self._team is not None:
            return self._team.escaped.copy()
        return (self.done & self._last_term)[:, None]

    def close(self) -> None:
        """Nothing to release (kept for the vector-env interface)."""
