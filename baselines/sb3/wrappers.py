"""Gymnasium wrappers that `vistrack train` puts around the single-agent views.

* `ActionRepeat(env, k)`: the learner decides every `k` env steps and its action is held in
  between (rewards summed, the episode ends at the first sub-step that ends it). The env and
  its dt are unchanged; the decision horizon is `k` times shorter, which makes exploration
  coherent and credit assignment easier. `SB3Policy` holds its actions for the same `k`
  steps when it plays (the sidecar records `action_repeat`), so a model acts as it trained.
* `ActionGain(env, gain)`: the learner's action times `gain`, back into the unit disc (so that
  the deterministic policy, the Gaussian's mean, reaches full speed; `SB3Policy` applies it too).
* `OcclusionShaping(env, weight, gamma)`: potential-based reward shaping toward (or, with a
  negative weight, away from) occlusion.
* `FiniteStarts(env, corner, v_p, v_e)`: on a corner-game map, redraws the env's seeded
  random start until the corner game's guaranteed tracking time T*(p0, e0) is finite. From
  the other starts the analytic pursuer wins whatever the evader does, so training on them
  teaches an evader nothing; the stress test plays the same kind of starts.

Both are picklable (they run in SubprocVecEnv workers) and keep the wrapped view's
`world_state()` reachable through ``env.unwrapped``.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, SupportsFloat

import gymnasium as gym
import numpy as np

from vistrack.envs.errors import InputError

if TYPE_CHECKING:
    from vistrack.envs.state import WorldState
    from vistrack.policies.corner import Corner

MAX_REDRAWS = 10_000
SHAPING_TERMINALS = ("zero", "keep")
"""`OcclusionShaping`'s choices for the potential after a terminating step."""


class ActionRepeat(gym.Wrapper):
    """Hold each action for `repeat` env steps (see the module docstring)."""

    def __init__(self, env: gym.Env, repeat: int) -> None:
        if isinstance(repeat, bool) or not isinstance(repeat, int) or repeat < 1:
            raise InputError(f"action_repeat must be an int >= 1, got {repeat!r}")
        super().__init__(env)
        self.repeat = repeat

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        total = 0.0
        for _ in range(self.repeat):
            obs, reward, terminated, truncated, info = self.env.step(action)
            total += float(reward)
            if terminated or truncated:
                break
        return obs, total, terminated, truncated, info


class OcclusionShaping(gym.Wrapper):
    """Potential-based shaping: Phi(s) = -weight * clearance - distance_weight * |p - e|.

    The clearance is the distance from the pursuer-evader segment to the nearest convex obstacle
    vertex in m (line of sight breaks when the segment sweeps across such a vertex), |p - e|
    the players' distance in m. The shaped reward is r + gamma * Phi(s') - Phi(s), with Phi = 0
    after the episode ends, which leaves the optimal policies unchanged (Ng, Harada and Russell
    1999) while rewarding an evader (weight > 0) for moving the sight line toward a corner, and
    a pursuer (weight < 0, distance_weight > 0) for keeping it clear and closing in. `gamma`
    must be the learner's discount.

    ``terminal="keep"`` uses Phi of the final state instead of 0 after a terminating step. The
    shaping then sums to gamma^T Phi(s_T) - Phi(s0): for a pursuer with distance_weight w it
    charges w * |p - e| at the moment LOS breaks, where the "zero" convention refunds it (with
    Phi = -w |p - e| < 0, losing LOS far away would pay +w |p - e|, which taught pursuers to
    hang back). This is no longer policy-invariant; it favours losing LOS, if at all, close by.
    """

    def __init__(self, env: gym.Env, weight: float, gamma: float, distance_weight: float = 0.0,
                 terminal: str = "zero") -> None:
        super().__init__(env)
        if terminal not in SHAPING_TERMINALS:
            raise InputError(f"terminal must be one of {SHAPING_TERMINALS}, got {terminal!r}")
        self.weight, self.gamma, self.distance_weight = float(weight), float(gamma), float(distance_weight)
        self.terminal = terminal
        from vistrack.envs.maps import convex_vertex_mask

        view: Any = env.unwrapped
        tmap = view.map  # static: there is no world_state() before the first reset()
        parts = [p[convex_vertex_mask(p)] for p in tmap.obstacles]
        self._vertices = np.concatenate(parts) if parts else np.zeros((0, 2))
        self._phi = 0.0

    def potential(self) -> float:
        """Phi of the current state."""
        state = _world_state(self.env)
        p = np.asarray(state.positions["pursuer_0"])
        d = np.asarray(state.positions["evader_0"]) - p
        phi = -self.distance_weight * float(np.hypot(d[0], d[1]))
        if len(self._vertices):
            rel = self._vertices - p
            t = np.clip(rel @ d / max(float(d @ d), 1e-12), 0.0, 1.0)
            gap = rel - t[:, None] * d
            phi -= self.weight * float(np.sqrt(np.min(np.einsum("ij,ij->i", gap, gap))))
        return phi

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self._phi = self.potential()
        return obs, info

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        phi = 0.0 if terminated and self.terminal == "zero" else self.potential()
        shaped = float(reward) + self.gamma * phi - self._phi
        self._phi = phi
        return obs, shaped, terminated, truncated, info


def into_unit_disc(v: np.ndarray) -> np.ndarray:
    """(..., 2) float64 vectors, those longer than 1 scaled back onto the unit circle (direction
    kept): actions are velocities of at most full speed. Row by row the same float operations for
    any shape (the scalar and batched learned policies agree bit for bit)."""
    n = np.hypot(v[..., 0], v[..., 1])[..., None]
    return np.where(n > 1.0, v / np.where(n > 1.0, n, 1.0), v)


def gain_action(action: Any, gain: float) -> np.ndarray:
    """`gain` * action, scaled back into the unit disc if longer (direction kept), float32."""
    return into_unit_disc(float(gain) * np.asarray(action, dtype=np.float64).reshape(2)).astype(np.float32)


class ActionGain(gym.Wrapper):
    """Multiply the learner's action by `gain` (then back into the unit disc, direction kept).

    A Gaussian policy's mean only reaches full speed at |mean| = 1; the deterministic policy a
    model plays with is that mean, and exploration noise lets a policy do well in training
    with a small mean (slow when played). A gain > 1 lets the mean saturate early; pair it with
    ``log_std_init = -ln(gain)`` to keep the same exploration. `SB3Policy` applies the same
    gain when it plays (the sidecar records `action_gain`).
    """

    def __init__(self, env: gym.Env, gain: float) -> None:
        if not (isinstance(gain, int | float) and math.isfinite(gain) and gain > 0):
            raise InputError(f"action_gain must be a finite number > 0, got {gain!r}")
        super().__init__(env)
        self.gain = float(gain)

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        return self.env.step(gain_action(action, self.gain))


class FiniteStarts(gym.Wrapper):
    """Redraw corner-map starts until T*(p0, e0) is finite (see the module docstring).

    Args:
        env: a single-agent view on a corner-game map.
        corner: the map's corner (`vistrack.policies.starts.corner_game`).
        v_p: pursuer speed in m/s.
        v_e: evader speed in m/s.
    """

    def __init__(self, env: gym.Env, corner: Corner, v_p: float, v_e: float) -> None:
        super().__init__(env)
        self.corner, self.v_p, self.v_e = corner, float(v_p), float(v_e)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(seed=seed, options=options)
        if options:
            return obs, info  # explicit starts are kept as given
        for _ in range(MAX_REDRAWS):
            if math.isfinite(self.t_star()):
                return obs, info
            obs, info = self.env.reset()  # the view's RNG moves on: redraws are seeded too
        raise InputError(f"no corner start with finite T* in {MAX_REDRAWS} draws at wedge angle "
                         f"{self.corner.wedge_angle} rad, v_e/v_p = {self.v_e / self.v_p}: the pursuer wins everywhere")

    def t_star(self) -> float:
        """T*(p0, e0) of the current positions (`vistrack.policies.starts.corner_t_star`)."""
        from vistrack.policies.starts import corner_t_star

        state = _world_state(self.env)
        return corner_t_star(state.positions, self.corner, self.v_p, self.v_e)


def finite_starts(env_kwargs: dict[str, Any], seeds: list[int]) -> dict[int, dict[str, tuple[float, float]]]:
    """Seed -> corner-map start positions with finite T* (`vistrack.policies.starts.finite_starts`)."""
    from vistrack.envs.config import EnvConfig
    from vistrack.envs.maps import load_map
    from vistrack.policies.starts import corner_game
    from vistrack.policies.starts import finite_starts as draw

    cfg = EnvConfig(**env_kwargs)
    corner = corner_game(load_map(cfg.map, **cfg.map_params))
    if corner is None:
        raise InputError(f"starts='finite' needs a corner-game map (one convex wedge whose edges run to the "
                         f"bounds), got {cfg.map!r}")
    return draw(env_kwargs, seeds, corner, cfg.v_p, cfg.v_e, max_draws=MAX_REDRAWS)[0]


def _world_state(env: gym.Env) -> WorldState:
    """The exact world of the single-agent view under `env` (its `world_state()` accessor)."""
    view: Any = env.unwrapped
    return view.world_state()
