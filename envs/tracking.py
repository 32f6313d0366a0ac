"""Tracking: visibility-based pursuit-evasion among polygonal obstacles (PettingZoo ParallelEnv).

One or more pursuers must keep a line of sight (LOS) to one or more evaders among static
polygonal obstacles (Zou, Emadi, Bhattacharya, "On the Optimal Policies for Visibility-Based
Target Tracking"). Both sides are holonomic discs; an evader leaves the episode the step it is
hidden from every pursuer; the episode ends when every evader has left (the evaders win) or is
truncated after `max_cycles` steps (the pursuers win). With one evader (the default) this is the
paper's game; several evaders: "Several evaders" below.

| Import            | `pettingzoo.make("parallel", "vistrack/tracking-v0")`, `vistrack.envs`    |
|-------------------|---------------------------------------------------------------------------|
| Registry ids      | PettingZoo "vistrack/tracking-v0"; Gymnasium "vistrack/Evader-v0",        |
|                   | "vistrack/Pursuer-v0" (single-agent views, registered by                  |
|                   | `vistrack.baselines`)                                                     |
| Agents            | `["pursuer_0", ..., "pursuer_{n-1}", "evader_0", ..., "evader_{m-1}"]`,   |
|                   | n = `n_pursuers` (1), m = `n_evaders` (1)                                 |
| Action shape      | (2,) float32 in [-1, 1]^2                                                 |
| Observation shape | (5 + 5 (A - 1) + n_rays + 2 n_corners,) float32, A = n + m (34 default)   |
| State shape       | (4 A + 1 + n m,) float32                                                  |

Frame and units: world coordinates in m, time in s, angles in rad counter-clockwise from +x
(`vistrack.envs.state`). The "corner" map is exactly the corner solver's frame.

## Actions
A velocity command: the action is clipped to the unit disc and scaled by the agent's max speed
(`v_p` or `v_e`), so (1, 0) moves at full speed along +x; a huge finite action is clipped like
any other. NaN/inf or a wrong shape raises a ValueError naming the agent. Agents pass through each other and slide along obstacles and the
bounds; they never overlap an obstacle (see `vistrack.envs.world`).

## Observations (per agent; on open maps, without bounds, clipped to the Box)
With `L` = the map size (larger side of the bounds) and `c` = the bounds' centre:

| Index             | Meaning                                                          | Range   |
|-------------------|------------------------------------------------------------------|---------|
| 0:2               | own position, (p - c) / (L / 2)                                  | [-1, 1] |
| 2:4               | own velocity / own max speed                                     | [-1, 1] |
| 4                 | elapsed fraction, step / max_cycles                              | [0, 1]  |
| 5+5k : 7+5k       | other agent k: relative position (p_k - p) / L                   | [-1, 1] |
| 7+5k : 9+5k       | other agent k: velocity / its max speed                          | [-1, 1] |
| 9+5k              | other agent k: 1 if the line of sight to it is clear, else 0     | [0, 1]  |
| 5A : 5A+R         | range scan, R = n_rays: distance to the nearest obstacle or wall | [0, 1]  |
|                   | along angle 2 pi j / R (world frame, j = 0 along +x), / L        |         |
| 5A+R : 5A+R+2K    | K = n_corners nearest convex obstacle vertices inside the bounds,| [-1, 1] |
|                   | relative (v - p) / L, nearest first (x, y pairs); with fewer     |         |
|                   | corners the farthest repeats, all zeros on a map without any     |         |

Other agents come in this order: for a pursuer the evaders first (by index), then the other
pursuers by index; for an evader the pursuers by index, then the other evaders by index.
`state()` is the global state: for each agent in `possible_agents` order own position and
velocity as above (4 A values), the elapsed fraction, then each pursuer's LOS flag to each
evader, pursuer-major (pursuer i, evader k at index 4 A + 1 + i m + k).

Privileged (analytic) policies read the exact world from `TrackingEnv.world_state()`, a
`vistrack.envs.state.WorldState` snapshot (map, time, positions, velocities, speeds, radius,
visibility): the one documented accessor; never reach into private attributes.

## Line of sight, termination, truncation
A pursuer sees the evader when the segment between their centres meets no obstacle interior
(grazing a vertex still sees; exact, see `vistrack.envs.visibility`). After every step: if no
pursuer sees the evader, every agent is terminated (evader wins); otherwise, at step
`max_cycles` every agent is truncated (pursuers win). Termination wins a tie at the last step.

## Several evaders (`n_evaders` = m > 1)
Evader k is terminated the step no pursuer sees it (PettingZoo's convention for agents that
leave: `terminated[k]` is True that step, then k is no longer in `env.agents`, and it needs no
more actions). Its body stays where it escaped with zero velocity; every other agent's
observation block of it keeps that position, velocity 0 and LOS flag 0, and its flags in
`state()` are 0 (an evader still in the episode is always seen by some pursuer, so a pursuer's
flags show which evaders are left). The pursuers are terminated when the last evader leaves;
at `max_cycles` every agent still in the episode is truncated. Rewards are zero-sum per evader:
"zero_sum" gives an evader -dt per step after which it is still seen (0 the step it escapes)
and every pursuer the team reward +dt per such evader; "sparse" gives an evader +1 the step it
escapes and -1 if still tracked at the truncation, every pursuer minus the sum of those; a
callable is called with terminated = every evader has left. `world_state()` keeps every body
in `positions`, lists the escaped evaders in `escaped` (`state.evaders` leaves them out), and
gives each pair's sight in `sees`. The batched env plays the same team game (`vistrack.envs.batch.team`).

## Rewards (`reward=`)
* "zero_sum" (default): per step that ends with the evader visible, every pursuer gets +dt and
  the evader -dt; the step that breaks LOS gives 0. A pursuer's return is the tracking time.
* "sparse": 0 per step; at the end +1 to the winner's side and -1 to the other.
* a callable `fn(state: WorldState, terminated, truncated) -> {agent: reward}` (missing agents
  get 0; keep it picklable, e.g. a module-level function, if the env must pickle).

## Infos (per agent, from reset() on, every step: the same keys and types)
One fixed, numeric schema, so that libraries that build an info spec from the reset infos
(TorchRL, BenchMARL) or stack infos into arrays can use them as they are:

| Key        | Type                  | Meaning                                                      |
|------------|-----------------------|--------------------------------------------------------------|
| "visible"  | bool                  | a pursuer: it sees the evader; the evader: some pursuer does |
| "time"     | float                 | elapsed time in s, step * dt (0.0 at reset)                  |
| "winner"   | int                   | `WINNER_NONE` (0) while the episode runs, `WINNER_PURSUER`   |
|            |                       | (1) on truncation, `WINNER_EVADER` (2) on termination        |
| "broke_at" | (2,) float64 ndarray  | the evader's position at the step LOS broke (world frame, m);|
|            |                       | (0, 0) until then: read it only when winner == WINNER_EVADER |

With several evaders every agent's info also has "tracked_times" ((m,) float64, s: each
evader's tracked time so far, i.e. steps after which it was seen × dt, frozen once it left)
and "escaped" ((m,) bool); an evader's "visible", "winner" and "broke_at" are its own, a
pursuer's "visible" is whether it sees at least one evader still in the episode, its "winner"
the team's and its "broke_at" where the first evader escaped. With one evader the schema is
exactly the four keys above.

`WINNER_NAMES[code]` gives "none", "pursuer" or "evader" (`vistrack.envs.infos`; every dict
is a fresh object). "broke_at" is (0, 0), not NaN, before LOS breaks: NaN != NaN would fail
every equality-based determinism check (PettingZoo's `parallel_seed_test`, `data_equivalence`).

## reset
`reset(seed=None, options=None)`: clears the world (positions, velocities, time; the pymunk
space holds only the static map, so nothing of an episode survives it). Starts are uniformly random
free positions (map spawn boxes if given) with every pursuer seeing the evader, drawn from the
env's RNG (`np_random`, reseeded by `seed`). `options={"pursuer": (x, y), "evader": (x, y)}`
places agents exactly ("pursuer" means "pursuer_0"; agent ids work too; other keys are ignored,
as PettingZoo's API test passes junk options); ValueError if a position overlaps an obstacle or
leaves the bounds, or if the given positions are not mutually visible.

## Arguments
`TrackingEnv(config: EnvConfig | None = None, *, render_mode=None, **overrides)`, overrides
being `EnvConfig` fields (a mistyped name raises `ConfigError`, a ValueError and TypeError):
map ("corner"), map_params (the map's own parameters: wedge_angle (pi/2 rad) or wedge_deg for
"corner", map_seed (0) and n_obstacles (6) for "random"), game (`GameParams`: v_p (1.0 m/s),
v_e (0.8 m/s), dt (0.05 s), radius (0.1 m), max_cycles (600 steps)), n_rays (16), n_corners
(4), n_pursuers (1), n_evaders (1), reward ("zero_sum"). The game fields and the map parameters wedge_angle,
map_seed, n_obstacles are also accepted as flat keywords (`v_e=0.5`, `wedge_angle=1.0`).
render_mode: "human" or "rgb_array".

## Batched
`vistrack.envs.BatchTrackingEnv(num_envs, **same arguments)` steps B worlds of this env at once
with the same semantics (world i seeded s + i is this env seeded s + i; `vistrack.envs.batch`),
several evaders included (`vistrack.envs.batch.team`).

## Version History
* v0: initial release. Later, without a version bump (no episode changed): contact decided by
  `vistrack.envs.contact` on every pymunk release (moves bit-identical to pymunk 7.4's), the
  action norm as sqrt(x^2 + y^2) instead of `math.hypot` (a clipped command may differ in its
  last bit; 211 of 216 policy episodes bit-identical, the rest within 4e-15 m, none with another
  outcome or length: `scripts/compare_scalar_change.py`), huge finite actions clipped, and
  equidistant corners listed in index order (a stable sort). Also without a bump (observations,
  dynamics and rewards unchanged): the fixed info schema above (before: a string "winner" and
  "broke_at" only at the end); `state()`, `world_state()`, `render()` raise before `reset()`;
  `render(mode)` accepted; PettingZoo ids registered only where PettingZoo has a registry.
  Also without a bump: a spatial index on big maps (the brute force's answers, `vistrack.envs.
  spatial`), and the range scan as plain float64 per pair instead of a machine-dependent BLAS
  product (last-bit moves in 7.7% of 3.2 M scan values, none in a float32 observation).
  Also without a bump: `n_evaders` (several evaders; with the default 1 every observation,
  reward, info, state and frame is bit-identical to before).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping
from typing import Any

import numpy as np
from gymnasium import logger, spaces
from gymnasium.utils import seeding
from pettingzoo import ParallelEnv

from vistrack.envs.config import ConfigError, EnvConfig
from vistrack.envs.infos import WINNER_EVADER, WINNER_NONE, WINNER_PURSUER, info_dicts, team_info_dicts
from vistrack.envs.maps import load_map, map_source
from vistrack.envs.maps.playable import check_playable
from vistrack.envs.observation import Observer
from vistrack.envs.placement import parse_options, place_agents
from vistrack.envs.state import WorldState
from vistrack.envs.team import team_rewards
from vistrack.envs.visibility import line_of_sight
from vistrack.envs.world import World

TRAIL = 120  # steps of trail kept for rendering


def clip_command(ax: float, ay: float, speed: float) -> tuple[float, float]:
    """A finite action clipped to the unit disc and scaled by `speed` (m/s). The norm is
    sqrt(ax^2 + ay^2) in plain float64 (as the batched env computes it, bit for bit); a huge
    finite action is scaled down first so that its norm cannot overflow."""
    s = ax * ax + ay * ay
    if s == math.inf:
        m = max(abs(ax), abs(ay))
        ax, ay = ax / m, ay / m
        s = ax * ax + ay * ay
    norm = math.sqrt(s)
    k = speed / (norm if norm > 1.0 else 1.0)
    return ax * k, ay * k


class TrackingEnv(ParallelEnv[str, np.ndarray, np.ndarray]):
    """The tracking game as a PettingZoo ParallelEnv (the module docstring is its doc page)."""

    metadata: dict[str, Any] = {"name": "tracking_v0", "render_modes": ["human", "rgb_array"], "render_fps": 30,
                "is_parallelizable": True}

    def __init__(self, config: EnvConfig | None = None, *, render_mode: str | None = None,
                 **overrides: Any) -> None:
        if config is not None and not isinstance(config, EnvConfig):
            raise ConfigError(f"config must be an EnvConfig, got {type(config).__name__}")
        self.config = (config or EnvConfig()).with_overrides(**overrides)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ConfigError(f"render_mode must be None or one of {self.metadata['render_modes']}, "
                              f"got {render_mode!r}")
        self.render_mode = render_mode
        cfg = self.config
        self.map = load_map(cfg.map, **cfg.map_params)
        check_playable(self.map, cfg.radius, map_source(cfg.map, self.map))
        self.possible_agents = cfg.agent_ids()
        self.agents: list[str] = []
        n, m = cfg.n_pursuers, cfg.n_evaders
        a_count = n + m
        self._n, self._m = n, m
        self._index = {a: i for i, a in enumerate(self.possible_agents)}
        self._max_speeds = np.array([cfg.v_p] * n + [cfg.v_e] * m, dtype=np.float64)
        self._speed_list = [float(v) for v in self._max_speeds]
        self._world = World(self.map, cfg.radius, self._max_speeds, cfg.dt)
        self._indexed = self.map.occluders.index  # built now: `spatial.index_mode` is read here
        self._observer = Observer(self.map, self._world, n, cfg.n_rays, cfg.n_corners, m)
        self.observation_spaces = {a: self._observer.observation_space() for a in self.possible_agents}
        self.action_spaces = {a: spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)
                              for a in self.possible_agents}
        self.state_space = self._observer.state_space()
        self.np_random, self._np_random_seed = seeding.np_random(None)
        self._step = 0
        self._vis = np.ones((a_count, a_count), dtype=bool)
        self._trail: deque[np.ndarray] = deque(maxlen=TRAIL)
        self._broke_at: np.ndarray | None = None
        self._escaped = np.zeros(m, dtype=bool)       # evaders that have left the episode
        self._lines = np.ones(m, dtype=bool)          # evaders in the episode when the last step began
        self._tracked = np.zeros(m, dtype=np.int64)   # steps after which each evader was still seen
        self._broke = np.zeros((m, 2))                # where each evader escaped
        self._renderer: Any = None
        self._started = False  # reset() has run: state(), world_state() and render() need it

    # ------------------------------------------------------------ PettingZoo API

    def observation_space(self, agent: str) -> spaces.Box:
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Box:
        return self.action_spaces[agent]

    def observation_layout(self, agent: str) -> list[tuple[str, int]]:
        """`agent`'s observation fields in order, as (name, size) pairs (the table above)."""
        if agent not in self.observation_spaces:
            raise ValueError(f"unknown agent {agent!r}; agents: {self.possible_agents}")
        return self._observer.layout()

    @property
    def max_cycles(self) -> int:
        return self.config.max_cycles

    @max_cycles.setter
    def max_cycles(self, value: int) -> None:  # pettingzoo.test.parallel_api_test sets it
        self.config = self.config.with_overrides(max_cycles=value)

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[dict[str, np.ndarray], dict[str, dict[str, Any]]]:
        if seed is not None:
            self.np_random, self._np_random_seed = seeding.np_random(seed)
        # the pymunk space holds only static shapes: reused, see World; _place sets positions and velocities
        place_agents(self._world, self.map, self.possible_agents, self._n, self.np_random,
                     parse_options(options, self._world, self.possible_agents, self._n))
        self.agents = list(self.possible_agents)
        self._step = 0
        self._broke_at = None
        self._escaped[:] = False
        self._lines[:] = True
        self._tracked[:] = 0
        self._broke[:] = 0.0
        self._started = True
        self._vis = self._los_matrix()
        self._trail.clear()
        if self.render_mode is not None:
            self._trail.append(self._world.positions.copy())
        if self._m > 1:  # the team schema from reset() on, as every step gives it
            infos = self._team_infos(WINNER_NONE, np.full(self._m, WINNER_NONE))
        else:
            infos = self._infos(True, WINNER_NONE)
        obs = self._observe()
        if self.render_mode == "human":
            self.render()
        return obs, infos

    def step(self, actions: Mapping[str, Any]) -> tuple[dict[str, np.ndarray], dict[str, float],
                                                       dict[str, bool], dict[str, bool],
                                                       dict[str, dict[str, Any]]]:
        if not self.agents:
            raise RuntimeError("step() on a finished episode: call reset() first")
        if self._m > 1:
            return self._team_step(actions)
        cfg = self.config
        self._world.move(self._commands(actions))
        self._step += 1
        self._vis = self._los_matrix()
        terminated = not bool(self._vis[:self._n, self._n].any())
        truncated = not terminated and self._step >= cfg.max_cycles
        agents = self.agents
        rewards = self._rewards(terminated, truncated)
        if terminated:
            self._broke_at = self._world.positions[self._n].copy()
            self._broke[0] = self._broke_at
            self._escaped[0] = True
        else:
            self._tracked[0] += 1
        winner = WINNER_EVADER if terminated else WINNER_PURSUER if truncated else WINNER_NONE
        infos = self._infos(not terminated, winner)
        obs = self._observe()
        terms = dict.fromkeys(agents, terminated)
        truncs = dict.fromkeys(agents, truncated)
        if self.render_mode is not None:
            self._trail.append(self._world.positions.copy())
        if terminated or truncated:
            self.agents = []
        if self.render_mode == "human":
            self.render()
        return obs, rewards, terms, truncs, infos

    def _team_step(self, actions: Mapping[str, Any]) -> tuple[dict[str, np.ndarray], dict[str, float],
                                                              dict[str, bool], dict[str, bool],
                                                              dict[str, dict[str, Any]]]:
        """`step` with several evaders: each leaves the step it is hidden from every pursuer."""
        n, cfg = self._n, self.config
        self._world.move(self._commands(actions))
        self._step += 1
        before = ~self._escaped
        self._lines = before.copy()
        self._vis = self._los_matrix()
        seen = self._vis[:n, n:].any(axis=0)
        gone = before & ~seen                                     # escaped at this step
        agents = self.agents
        self._escaped |= gone
        self._tracked += before & seen
        for k in np.flatnonzero(gone):
            self._broke[k] = self._world.positions[n + k]
            if self._broke_at is None:
                self._broke_at = self._broke[k].copy()
        self._world.velocities[n:][self._escaped] = 0.0
        self._vis[n:][self._escaped] = False                      # escaped evaders are seen by no one
        self._vis[:, n:][:, self._escaped] = False
        all_gone = bool(self._escaped.all())
        truncated = not all_gone and self._step >= cfg.max_cycles
        if callable(cfg.reward):
            got = cfg.reward(self.world_state(), all_gone, truncated)
            rewards = {a: float(got.get(a, 0.0)) for a in agents}
        else:
            rewards = team_rewards(cfg.reward, cfg.dt, agents, gone, before & seen, truncated)
        team = WINNER_EVADER if all_gone else WINNER_PURSUER if truncated else WINNER_NONE
        ev_win = np.where(self._escaped, WINNER_EVADER, WINNER_PURSUER if truncated else WINNER_NONE)
        infos = self._team_infos(team, ev_win)
        obs = self._observe()
        terms = {a: bool(gone[self._index[a] - n]) if a.startswith("evader") else all_gone for a in agents}
        truncs = {a: truncated and not terms[a] for a in agents}
        if self.render_mode is not None:
            self._trail.append(self._world.positions.copy())
        self.agents = [] if all_gone or truncated else [a for a in agents if not terms[a]]
        if self.render_mode == "human":
            self.render()
        return obs, rewards, terms, truncs, infos

    def state(self) -> np.ndarray:
        """The global state (see the module docstring); RuntimeError before the first reset()."""
        self._require_reset("state")
        return self._observer.state(self._world, self._vis, self._step / self.config.max_cycles)

    def world_state(self) -> WorldState:
        """The exact world now (a snapshot with copied arrays): the privileged policies' accessor.

        RuntimeError before the first `reset()` (there is no world yet).
        """
        self._require_reset("world_state")
        w, n = self._world, self._n
        ids = self.possible_agents
        evs = ids[n:]
        active = [k for k in range(self._m) if not self._escaped[k]]
        return WorldState(
            map=self.map, time=self._step * self.config.dt, dt=self.config.dt,
            positions={a: w.positions[i].copy() for i, a in enumerate(ids)},
            velocities={a: w.velocities[i].copy() for i, a in enumerate(ids)},
            max_speeds={a: float(self._max_speeds[i]) for i, a in enumerate(ids)},
            radius=self.config.radius,
            visible={a: bool(self._vis[i, n:].any()) if self._m > 1 else bool(self._vis[i, n])
                     for i, a in enumerate(ids[:n])},
            sees={(a, evs[k]): bool(self._vis[i, n + k]) for i, a in enumerate(ids[:n]) for k in active},
            escaped=frozenset(evs[k] for k in range(self._m) if self._escaped[k]))

    def render(self, mode: str | None = None) -> np.ndarray | None:
        """The frame as an RGB array ("rgb_array") or in a window ("human"); RuntimeError before reset().

        `mode` is accepted and ignored (RLlib calls ``env.render(mode)``): `render_mode` decides.
        """
        if self.render_mode is None:
            logger.warn("render() called without a render_mode: pass render_mode='rgb_array' or 'human'")
            return None
        self._require_reset("render")
        if self._renderer is None:
            from vistrack.envs.render import Renderer

            self._renderer = Renderer(self.map, self._world.box, self.metadata["render_fps"],
                                      human=self.render_mode == "human")
        broke = [self._broke[k] if self._escaped[k] else None for k in range(self._m)]
        return self._renderer.draw(self._world.positions, self._n, self.config.radius,
                                   self._vis[:self._n, self._n:], list(self._trail), broke, self._lines)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_renderer"] = None
        return state

    # ------------------------------------------------------------ internals

    def _require_reset(self, what: str) -> None:
        if not self._started:
            raise RuntimeError(f"{what}() before reset(): call reset() first (there is no world yet)")

    def _infos(self, evader_visible: bool, winner: int) -> dict[str, dict[str, Any]]:
        return info_dicts(self.agents, self._vis[:self._n, self._n], evader_visible,
                          self._step * self.config.dt, winner, self._broke_at)

    def _team_infos(self, team_winner: int, evader_winners: np.ndarray) -> dict[str, dict[str, Any]]:
        dt = self.config.dt
        return team_info_dicts(self.agents, self.possible_agents[self._n:], self._vis[:self._n, self._n:],
                               self._escaped, self._tracked * dt, self._step * dt, team_winner,
                               evader_winners, self._broke, self._broke_at)

    def _commands(self, actions: Mapping[str, Any]) -> list[tuple[float, float]]:
        """Validated actions -> velocity commands in m/s for every body (plain floats: A is small);
        evaders that have left the episode stand still."""
        agents = self.agents
        if not isinstance(actions, Mapping):
            raise ValueError(f"actions must be a dict agent -> action, got {type(actions).__name__}")
        if len(actions) != len(agents) or not all(a in actions for a in agents):
            missing = [a for a in agents if a not in actions]
            if missing:
                raise ValueError(f"no action for {missing[0]}; step() needs one for each of {agents}")
            raise ValueError(f"actions for unknown or finished agents {sorted(set(actions) - set(agents))}")
        cmd = []
        for a in agents:
            x = actions[a]
            if not (type(x) is np.ndarray and x.shape == (2,) and x.dtype.kind == "f"):
                try:
                    x = np.asarray(x, dtype=np.float64)
                except OverflowError:  # a Python int beyond float64
                    raise ValueError(f"action for {a} is too large for a float64: {actions[a]!r}") from None
                except (TypeError, ValueError):
                    raise ValueError(f"action for {a} must be 2 numbers, got {actions[a]!r}") from None
                if x.shape != (2,):
                    raise ValueError(f"action for {a} must have shape (2,), got shape {x.shape}")
            ax, ay = float(x[0]), float(x[1])
            if not (math.isfinite(ax) and math.isfinite(ay)):
                raise ValueError(f"action for {a} is not finite: {actions[a]!r}")
            cmd.append(clip_command(ax, ay, self._speed_list[self._index[a]]))
        if len(cmd) < len(self.possible_agents):
            full = dict.fromkeys(self.possible_agents, (0.0, 0.0))
            full.update(zip(agents, cmd, strict=True))
            return list(full.values())
        return cmd

    def _los_matrix(self) -> np.ndarray:
        p = self._world.positions
        a_count = self._n + self._m
        vis = np.ones((a_count, a_count), dtype=bool)
        occ = self.map.occluders
        out = [False] * self._n + [bool(e) for e in self._escaped]   # escaped evaders: not looked at
        for i in range(a_count):
            for j in range(i + 1, a_count):
                vis[i, j] = vis[j, i] = False if out[i] or out[j] else line_of_sight(p[i], p[j], occ)
        return vis

    def _rewards(self, terminated: bool, truncated: bool) -> dict[str, float]:
        reward = self.config.reward
        agents = self.agents
        if reward == "zero_sum":
            r = 0.0 if terminated else self.config.dt
            return {a: (r if a.startswith("pursuer") else -r) for a in agents}
        if reward == "sparse":
            r = -1.0 if terminated else (1.0 if truncated else 0.0)
            return {a: (r if a.startswith("pursuer") else -r) for a in agents}
        got = reward(self.world_state(), terminated, truncated)
        return {a: float(got.get(a, 0.0)) for a in agents}

    def _observe(self) -> dict[str, np.ndarray]:
        out = self._observer.observe(self._world, self._vis, self._step / self.config.max_cycles)
        return {a: out[self._index[a]] for a in self.agents}

