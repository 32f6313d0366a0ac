"""`BatchVecEnv`: an SB3 `VecEnv` of one learner in B worlds of a `BatchTrackingEnv`.

    from vistrack.baselines import make_vec_env
    venv = make_vec_env("evader", ["greedy", "corner"], 256, map="pillars")   # SB3 VecEnv
    model = PPO("MlpPolicy", venv)

World i is the scalar single-agent view (`vistrack.baselines.sb3.single_agent`, wrapped as
`vistrack train` wraps it: `ActionRepeat`, `ActionGain`, a horizon, finite-T* starts, occlusion
shaping) started from the same positions: the same observations, rewards, episode ends and
terminal observations for the same learner actions (`tests/baselines/test_batch_vec_env.py`
checks this episode by episode against the scalar views). The opponents are batched policies
(`vistrack.baselines.sb3.batch_opponents`): a pool of names is drawn per world per episode.

SB3 conventions (those of its `DummyVecEnv`):

* ``step`` returns obs (B, D) float32, rewards (B,) float32, dones (B,) bool and B info dicts;
  a world whose episode ended is reset in the same step: the returned row is the new episode's
  first observation and ``info["terminal_observation"]`` the last one of the ended episode;
* ``info["TimeLimit.truncated"]`` is True when the episode was cut by the step limit
  (`max_cycles`, the pursuers' win) or the training `horizon` and not ended by a termination,
  so SB3 bootstraps the value there; False at a termination (LOS broke);
* ``info["episode"]`` = {"r": return, "l": decisions, "t": s since creation} at an episode's end,
  the env's own reward (without shaping), as SB3's ``Monitor`` writes it (``monitor=False`` leaves
  it out, for a `VecMonitor` on top); ``info["opponent"]`` names the drawn opponent and
  ``info["winner"]`` is the env's winner code;
* ``seed(s)`` gives world i the seed ``s + i`` for the next ``reset()``: its start positions are
  those of ``TrackingEnv.reset(seed=s + i)`` and its opponent draws come from
  ``np.random.default_rng(s + i)``; ``set_options`` places worlds (``{"pursuer": (x, y),
  "evader": (x, y)}``) at the next ``reset()``.

Decisions: a learner action is held for `action_repeat` env steps (rewards summed); a world
whose episode ends inside the block freezes until the block is over (`autoreset=False` in the
engine). The time is spent in the engine's kernels, the opponents' batched `act` and SB3 itself;
no Python loop runs over worlds except at episode ends (opponent draws, finite-T* redraws).
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvStepReturn

from vistrack.baselines.sb3.batch_opponents import OpponentPool
from vistrack.baselines.sb3.wrappers import MAX_REDRAWS, SHAPING_TERMINALS, into_unit_disc
from vistrack.envs.batch import BatchTrackingEnv
from vistrack.envs.errors import InputError

ROLES = ("evader", "pursuer")


class BatchVecEnv(VecEnv):
    """One learner (`role`) against a pool of opponents in `num_envs` batched worlds.

    Args:
        role: the learner, "evader" (evader_0) or "pursuer" (pursuer_0).
        against: opponent name(s) or model path(s), a pool when several; with several pursuers
            every pursuer that is not the learner plays from it.
        teammates: name(s) for the learner's own side (the other evaders of an evader learner with
            ``n_evaders`` > 1, the other pursuers of a pursuer learner); None: `against`, as before.
        num_envs: number of worlds B.
        action_repeat: env steps per learner decision (`ActionRepeat`).
        action_gain: learner actions times this, back into the unit disc (`ActionGain`).
        horizon: if > 0, episodes are truncated after this many env steps (`TimeLimit`).
        starts: "env" (the env's starts) or "finite" (corner map: redraw until T* is finite).
        shaping, shaping_distance, gamma, shaping_terminal: `OcclusionShaping`'s parameters
            (0 and 0: no shaping).
        monitor: write ``info["episode"]`` at episode ends.
        residual: (base policy name, scale): the learner's actions are bounded corrections of the
            base's (a batched policy of the learner's agent acting at every env step,
            `vistrack.baselines.sb3.residual`); None: the learner's actions are played.
        **env_kwargs: `TrackingEnv` / `BatchTrackingEnv` keyword arguments (map, v_e, ...).
    """

    def __init__(self, role: str, against: str | Sequence[str], num_envs: int, *, action_repeat: int = 1,
                 action_gain: float = 1.0, horizon: int = 0, starts: str = "env", shaping: float = 0.0,
                 shaping_distance: float = 0.0, gamma: float = 0.99, shaping_terminal: str = "zero",
                 monitor: bool = True, teammates: str | Sequence[str] | None = None,
                 residual: tuple[str, float] | None = None, **env_kwargs: Any) -> None:
        if role not in ROLES:
            raise ValueError(f"role must be one of {ROLES}, got {role!r}")
        names = (against,) if isinstance(against, str) else tuple(against)
        if not names or not all(isinstance(n, str) and n for n in names):
            raise ValueError(f"against must be a policy name or a non-empty list of names, got {against!r}")
        _check_settings(action_repeat, action_gain, horizon, starts, shaping_terminal)
        self.engine = BatchTrackingEnv(num_envs, autoreset=False, **env_kwargs)
        b = self.engine.num_envs
        self.role, self.against = role, names
        self.learner = f"{role}_0"
        self.agents = list(self.engine.possible_agents)
        self._k = self.agents.index(self.learner)
        mates = names if teammates is None else ((teammates,) if isinstance(teammates, str) else tuple(teammates))
        self.pools = {a: OpponentPool(mates if a.startswith(role) else names, a, b)
                      for a in self.agents if a != self.learner}
        self.action_repeat, self.action_gain, self.horizon = int(action_repeat), float(action_gain), int(horizon)
        self.starts = starts
        self._wedge = _finite_wedge(self.engine) if starts == "finite" else None
        self.t_star_max = math.inf
        """starts="finite": a start is also redrawn while its T* exceeds this cap (s); a curriculum
        (`vistrack.baselines.sb3.callbacks.TStarCurriculum`) raises it as training goes on."""
        self.shaping, self.shaping_distance = float(shaping), float(shaping_distance)
        self.gamma, self.shaping_terminal = float(gamma), shaping_terminal
        self._vertices = _convex_vertices(self.engine.map) if (self.shaping or self.shaping_distance) else None
        self.monitor = bool(monitor)
        self.residual = None
        if residual is not None:
            from vistrack.baselines.sb3.residual import BatchResidualBase

            self.residual = BatchResidualBase(residual[0], self.learner, residual[1])
        self.render_mode = None
        self.map = self.engine.map
        super().__init__(b, self.engine.observation_space(self.learner), self.engine.action_space(self.learner))
        self._obs: dict[str, np.ndarray] = {}
        self._rngs: list[np.random.Generator] = []
        self._phi = np.zeros(b)
        self._ret = np.zeros(b)
        self._len = np.zeros(b, dtype=np.int64)
        self._t0 = time.time()
        self._actions: np.ndarray | None = None

    @property
    def vectorised(self) -> bool:
        """Whether every opponent has a vectorised batched form (no scalar policy per world)."""
        return all(pool.vectorised for pool in self.pools.values()) and \
            (self.residual is None or self.residual.vectorised)

    # ------------------------------------------------------------ reset

    def reset(self) -> np.ndarray:
        b = self.num_envs
        seeds = self._seeds
        if all(s is not None for s in seeds):
            self._obs = self.engine.reset(seed=[int(s) for s in seeds])[0]  # type: ignore[arg-type]
            self._rngs = [np.random.default_rng(int(s)) for s in seeds]  # type: ignore[arg-type]
            if self.residual is not None:
                self.residual.reset([int(s) for s in seeds])  # type: ignore[arg-type]
        elif any(s is not None for s in seeds):
            raise ValueError("seed: give every world a seed (VecEnv.seed) or none")
        else:
            entropy = np.random.SeedSequence()
            self._rngs = [np.random.default_rng(s) for s in entropy.spawn(b)]
            self._obs = self.engine.reset(seed=[int(s.generate_state(1)[0] >> 1) for s in entropy.spawn(b)])[0]
            if self.residual is not None:
                self.residual.reset(None)
        self._place(self._options)
        all_rows = np.arange(b)
        self._redraw_finite(all_rows)
        self._begin(all_rows)
        self._reset_seeds()
        self._reset_options()
        self.reset_infos = [{"opponent": self._opponents(i)} for i in range(b)]
        return self._obs[self.learner].copy()

    def _place(self, options: Sequence[Mapping[str, Any]]) -> None:
        """Worlds with reset options are placed (grouped by the agents they place)."""
        groups: dict[tuple[str, ...], list[int]] = {}
        for i, opt in enumerate(options):
            if opt:
                groups.setdefault(tuple(sorted(opt)), []).append(i)
        for keys, rows in groups.items():
            mask = np.zeros(self.num_envs, dtype=bool)
            mask[rows] = True
            placed = {}
            for key in keys:
                arr = np.zeros((self.num_envs, 2))
                for i in rows:
                    arr[i] = options[i][key]
                placed[key] = arr
            self._obs = self.engine.reset(options={"reset_mask": mask, **placed})[0]

    def _redraw_finite(self, rows: np.ndarray) -> None:
        """Corner map, starts="finite": redraw the worlds `rows` until T*(p0, e0) is finite."""
        if self._wedge is None or not len(rows):
            return
        from vistrack.policies.starts import corner_t_star

        cfg = self.engine.config
        todo = rows
        for _ in range(MAX_REDRAWS):
            state = self.engine.world_state()
            t_star = [corner_t_star(state.world(int(i)).positions, self._wedge, cfg.v_p, cfg.v_e) for i in todo]
            bad = [int(i) for i, t in zip(todo, t_star, strict=True) if not (math.isfinite(t) and t <= self.t_star_max)]
            if not bad:
                return
            mask = np.zeros(self.num_envs, dtype=bool)
            mask[bad] = True
            self._obs = self.engine.reset(options={"reset_mask": mask})[0]
            todo = np.array(bad)
        cap = f" <= the curriculum's cap {self.t_star_max:g} s" if math.isfinite(self.t_star_max) else ""
        raise ValueError(f"no corner start with finite T*{cap} in {MAX_REDRAWS} draws at wedge angle "
                         f"{self._wedge.wedge_angle} rad, v_e/v_p = {cfg.v_e / cfg.v_p}: the pursuer wins everywhere")

    @property
    def t_star_bound(self) -> float:
        """starts="finite": an upper bound of every start's finite T* (s): the farthest evader start
        from the corner over v_e (a finite T* is at most R_e / v_e, when the evader runs to the corner)."""
        if self._wedge is None:
            raise ValueError("t_star_bound needs starts='finite'")
        bounds = self.engine.map.bounds
        if bounds is None:
            return math.inf
        x0, y0, x1, y1 = bounds
        far = max(math.dist(self._wedge.vertex, (x, y)) for x in (x0, x1) for y in (y0, y1))
        return far / self.engine.config.v_e

    def _begin(self, rows: np.ndarray) -> None:
        """Episodes start in worlds `rows` (already placed): opponents drawn, bookkeeping zeroed."""
        for pool in self.pools.values():
            pool.start(rows, self._rngs)
        self._ret[rows] = 0.0
        self._len[rows] = 0
        if self._vertices is not None:
            self._phi[rows] = self._potential(self.engine.world_state())[rows]

    # ------------------------------------------------------------ step

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self) -> VecEnvStepReturn:
        if self._actions is None:
            raise RuntimeError("step_wait() without step_async()")
        if not self._obs:
            raise RuntimeError("step() before reset(): call reset() first")
        b = self.num_envs
        action = _learner_actions(self._actions, b, self.action_gain)
        if self.residual is not None:  # the correction as `SB3Policy` plays it: clipped, in the unit disc
            from vistrack.baselines.sb3.batch_policy import _gain

            action = _gain(np.clip(np.asarray(self._actions, dtype=np.float32), -1.0, 1.0), self.action_gain)
        self._actions = None
        reward = np.zeros(b)
        ended = np.zeros(b, dtype=bool)       # the env ended the episode (LOS broke or max_cycles)
        cut = np.zeros(b, dtype=bool)         # the training horizon cut it
        final_obs = np.zeros((b, *self.observation_space.shape), dtype=np.float32)  # type: ignore[misc]
        final_phi = np.zeros(b)
        term = np.zeros(b, dtype=bool)
        winner = np.zeros(b, dtype=np.int8)
        for _ in range(self.action_repeat):
            live = ~(ended | cut)
            state = self.engine.world_state()
            acts = {a: pool.act(self._obs[a], state, live) for a, pool in self.pools.items()}
            acts[self.learner] = action if self.residual is None else \
                self.residual.actions(self._obs[self.learner], state, action)
            obs, rew, terms, truncs, step_infos = self.engine.step(acts)
            self._obs = obs
            reward[live] += rew[self.learner][live]
            now_ended = live & (terms[self.learner] | truncs[self.learner])
            now_cut = live & ~now_ended & (self.horizon > 0) & (self.engine.steps >= self.horizon)
            new = now_ended | now_cut
            term[now_ended] = terms[self.learner][now_ended]
            winner[now_ended] = step_infos[self.learner]["winner"][now_ended]
            final_obs[new] = obs[self.learner][new]
            if self._vertices is not None and new.any():
                final_phi[new] = self._potential(self.engine.world_state())[new]
            ended |= now_ended
            cut |= now_cut
            if (ended | cut).all():
                break
        done = ended | cut
        self._ret += reward
        self._len += 1
        shaped = reward
        if self._vertices is not None:
            phi = np.where(done, final_phi, self._potential(self.engine.world_state()))
            if self.shaping_terminal == "zero":
                phi[term] = 0.0
            shaped = reward + self.gamma * phi - self._phi
            self._phi = phi
        infos = self._infos(done, term, winner, final_obs)
        rows = np.flatnonzero(done)
        if len(rows):
            self._obs = self.engine.reset(options={"reset_mask": done})[0]
            self._redraw_finite(rows)
            self._begin(rows)
            if self.residual is not None:
                self.residual.reset(mask=done)
        return self._obs[self.learner].copy(), shaped.astype(np.float32), done, infos

    def _infos(self, done: np.ndarray, term: np.ndarray, winner: np.ndarray,
               final_obs: np.ndarray) -> list[dict[str, Any]]:
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        for i in np.flatnonzero(done):
            info = infos[i]
            info["terminal_observation"] = final_obs[i]
            info["TimeLimit.truncated"] = not bool(term[i])
            info["opponent"] = self._opponents(int(i))
            info["winner"] = int(winner[i])
            if self.monitor:
                info["episode"] = {"r": float(self._ret[i]), "l": int(self._len[i]),
                                   "t": round(time.time() - self._t0, 6)}
        return infos

    def _opponents(self, i: int) -> dict[str, str]:
        return {a: pool.drawn(i) for a, pool in self.pools.items()}

    def _potential(self, state: Any) -> np.ndarray:
        """`OcclusionShaping`'s potential of every world of `state` (a `BatchWorldState`), (B,)."""
        assert self._vertices is not None
        p = state.positions[:, 0]
        d = state.positions[:, int(state.evaders[0])] - p
        phi = -self.shaping_distance * np.hypot(d[:, 0], d[:, 1])
        v = self._vertices
        if len(v):
            rel = v[None, :, :] - p[:, None, :]                                    # (B, V, 2)
            dd = np.maximum(np.einsum("bi,bi->b", d, d), 1e-12)
            t = np.clip(np.einsum("bvi,bi->bv", rel, d) / dd[:, None], 0.0, 1.0)
            gap = rel - t[:, :, None] * d[:, None, :]
            phi = phi - self.shaping * np.sqrt(np.min(np.einsum("bvi,bvi->bv", gap, gap), axis=1))
        return phi

    # ------------------------------------------------------------ VecEnv plumbing

    def close(self) -> None:
        self.engine.close()

    def world_state(self) -> Any:
        """The engine's `BatchWorldState` (every world's exact state now)."""
        return self.engine.world_state()

    def _indices(self, indices: VecEnvIndices) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        if isinstance(indices, int):
            return [indices]
        return list(indices)

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        value = getattr(self, attr_name)  # every world shares this env's attributes
        return [value for _ in self._indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        if self._indices(indices) != list(range(self.num_envs)):
            raise ValueError(f"set_attr({attr_name!r}): the worlds of a batch share their attributes; "
                             "set it for all of them (indices=None)")
        setattr(self, attr_name, value)

    def env_method(self, method_name: str, *method_args: Any, indices: VecEnvIndices = None,
                   **method_kwargs: Any) -> list[Any]:
        raise NotImplementedError(f"env_method({method_name!r}): the worlds of a BatchVecEnv are arrays, "
                                  "not env objects; use .engine or .world_state()")

    def env_is_wrapped(self, wrapper_class: type, indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        raise NotImplementedError("a BatchVecEnv does not render; render one episode with `vistrack render`")


def _learner_actions(actions: np.ndarray, b: int, gain: float) -> np.ndarray:
    """(B, 2) float64 learner actions: checked, times `gain` back into the unit disc (`gain_action`)."""
    a = np.asarray(actions, dtype=np.float64)
    if a.shape != (b, 2):
        raise ValueError(f"actions must have shape ({b}, 2), got {a.shape}")
    if gain == 1.0:
        return a
    return into_unit_disc(gain * a).astype(np.float32).astype(np.float64)


def _check_settings(action_repeat: int, action_gain: float, horizon: int, starts: str, terminal: str) -> None:
    if isinstance(action_repeat, bool) or not isinstance(action_repeat, int) or action_repeat < 1:
        raise ValueError(f"action_repeat must be an int >= 1, got {action_repeat!r}")
    if not (isinstance(action_gain, int | float) and math.isfinite(action_gain) and action_gain > 0):
        raise ValueError(f"action_gain must be a finite number > 0, got {action_gain!r}")
    if isinstance(horizon, bool) or not isinstance(horizon, int) or horizon < 0:
        raise ValueError(f"horizon must be an int >= 0, got {horizon!r}")
    if starts not in ("env", "finite"):
        raise ValueError(f"starts must be 'env' or 'finite', got {starts!r}")
    if terminal not in SHAPING_TERMINALS:
        raise ValueError(f"shaping_terminal must be one of {SHAPING_TERMINALS}, got {terminal!r}")


def _finite_wedge(engine: BatchTrackingEnv) -> Any:
    """The map's corner (`vistrack.policies.corner.Corner`) if it is the corner game, from its geometry."""
    from vistrack.policies.starts import corner_game

    corner = corner_game(engine.map)
    if corner is None:
        raise InputError(f"starts='finite' needs a corner-game map (one convex wedge whose edges run to the "
                         f"bounds), got {engine.config.map!r}")
    return corner


def _convex_vertices(tmap: Any) -> np.ndarray:
    from vistrack.envs.maps import convex_vertex_mask

    parts = [p[convex_vertex_mask(p)] for p in tmap.obstacles]
    return np.concatenate(parts) if parts else np.zeros((0, 2))


def make_vec_env(role: str, against: str | Sequence[str], num_envs: int, **env_kwargs: Any) -> BatchVecEnv:
    """An SB3 `VecEnv` of `num_envs` batched worlds: the learner `role` against `against`.

    Args:
        role: "evader" or "pursuer".
        against: opponent policy name(s) or model path(s); several: a pool drawn per world per episode.
        num_envs: number of worlds.
        **env_kwargs: `TrackingEnv` arguments, and `BatchVecEnv`'s options (action_repeat,
            action_gain, horizon, starts, shaping, shaping_distance, gamma, shaping_terminal, monitor,
            teammates).

    Returns:
        A `BatchVecEnv` (see the module docstring for its conventions).
    """
    return BatchVecEnv(role, against, num_envs, **env_kwargs)
