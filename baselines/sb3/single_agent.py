"""Single-agent Gymnasium views of the tracking env: one learner, every other agent a fixed policy.

SB3 trains on these (registered as "vistrack/Evader-v0" and "vistrack/Pursuer-v0"):

    env = EvaderEnv(pursuer="greedy", map="pillars")          # learner = evader_0
    env = PursuerEnv(evader=["random", "greedy"], map="corner")   # learner = pursuer_0

The learner's observation, action space and reward are exactly its own in `TrackingEnv` (see
that module's doc page); `info` is its info dict. Opponents come from
`vistrack.policies.registry.make(name, agent)` and act with `policy.act(obs, env.world_state())`.
A list of names is an opponent pool: each episode draws one from the reset seed (Gymnasium's
`np_random`), so a seeded reset reproduces the opponent too; the drawn name is in
``info["opponent"]``. With several pursuers, `PursuerEnv` controls pursuer_0 and `teammates`
(a name or pool) drives the others; with several evaders, `EvaderEnv` controls evader_0 and its
`teammates` drive the other evaders.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from vistrack.envs.errors import InputError
from vistrack.envs.tracking import TrackingEnv
from vistrack.policies import registry
from vistrack.policies.base import Policy

PolicySpec = str | Sequence[str]


def _pool(spec: PolicySpec, what: str) -> tuple[str, ...]:
    names = (spec,) if isinstance(spec, str) else tuple(spec)
    if not names or not all(isinstance(n, str) and n for n in names):
        raise InputError(f"{what} must be a policy name or a non-empty list of names, got {spec!r}")
    return names


class _SingleAgentView(gym.Env):
    """A `TrackingEnv` seen by one learner; the other agents play fixed registry policies."""

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": TrackingEnv.metadata["render_fps"]}

    def __init__(self, learner: str, opponents: dict[str, tuple[str, ...]],
                 render_mode: str | None = None, **env_kwargs: Any) -> None:
        self.env = TrackingEnv(render_mode=render_mode, **env_kwargs)
        if learner not in self.env.possible_agents:
            raise InputError(f"learner {learner!r} is not an agent of {self.env.possible_agents}")
        self.learner = learner
        self.map = self.env.map  # the TrackingMap (static, so readable before reset())
        self.render_mode = render_mode
        self._pools = {a: opponents[a] for a in self.env.possible_agents if a != learner}
        self._cache: dict[tuple[str, str], Policy] = {}
        for agent, names in self._pools.items():  # fail early on unknown names
            for name in names:
                self._policy(agent, name)
        self.observation_space = self.env.observation_space(learner)
        self.action_space = self.env.action_space(learner)
        self._active: dict[str, Policy] = {}
        self._obs: dict[str, np.ndarray] = {}
        self.opponent: dict[str, str] = {}

    def _policy(self, agent: str, name: str) -> Policy:
        key = (agent, name)
        if key not in self._cache:
            self._cache[key] = registry.make(name, agent)
        return self._cache[key]

    def world_state(self) -> Any:
        """The inner env's `WorldState` (for privileged learners and debugging)."""
        return self.env.world_state()

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        rng = self.np_random
        env_seed = int(rng.integers(2**31 - 1))
        self.opponent = {}
        self._active = {}
        for agent, names in self._pools.items():
            name = names[int(rng.integers(len(names)))] if len(names) > 1 else names[0]
            policy = self._policy(agent, name)
            policy.reset(seed=int(rng.integers(2**31 - 1)))
            self._active[agent] = policy
            self.opponent[agent] = name
        obs, infos = self.env.reset(seed=env_seed, options=options)
        self._obs = obs
        info = dict(infos[self.learner])
        info["opponent"] = dict(self.opponent)
        return obs[self.learner], info

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if not self.env.agents:
            raise RuntimeError("step() on a finished episode: call reset() first")
        state = self.env.world_state()
        actions = {a: p.act(self._obs[a], state) for a, p in self._active.items() if a in self.env.agents}
        actions[self.learner] = action
        obs, rewards, terms, truncs, infos = self.env.step(actions)
        self._obs = obs
        info = dict(infos[self.learner])
        info["opponent"] = dict(self.opponent)
        return (obs[self.learner], float(rewards[self.learner]), bool(terms[self.learner]),
                bool(truncs[self.learner]), info)

    def render(self) -> np.ndarray | None:
        return self.env.render()

    def close(self) -> None:
        self.env.close()


class EvaderEnv(_SingleAgentView):
    """The learner is evader_0; every pursuer plays `pursuer` (a policy name or a pool).

    With ``n_evaders=m > 1`` the other evaders (evader_1..) play `teammates` (fixed policies, each
    drawn from the pool on its own); the learner's reward is its own (-dt per step after which it is
    still seen) and its episode ends the step it escapes (or at the limit), whatever its teammates do.

    Args:
        pursuer: registry name(s) of the pursuers' policy.
        render_mode: "human", "rgb_array" or None.
        teammates: registry name(s) for evader_1.. (only with n_evaders > 1; default the team-aware
            "team-split").
        **env_kwargs: `TrackingEnv` arguments (map, v_p, v_e, dt, max_cycles, ...).
    """

    def __init__(self, pursuer: PolicySpec = "greedy", render_mode: str | None = None, *,
                 teammates: PolicySpec = "team-split", **env_kwargs: Any) -> None:
        pool = _pool(pursuer, "pursuer")
        n = int(env_kwargs.get("n_pursuers", 1))
        m = env_kwargs.get("n_evaders", 1)
        pools = {f"pursuer_{i}": pool for i in range(n)}
        mates = _pool(teammates, "teammates")
        for k in range(1, m if isinstance(m, int) else 1):
            pools[f"evader_{k}"] = mates
        super().__init__("evader_0", pools, render_mode, **env_kwargs)


class PursuerEnv(_SingleAgentView):
    """The learner is pursuer_0; the evader plays `evader`, other pursuers `teammates`.

    With ``n_evaders=m > 1`` every evader plays `evader` (each drawn from the pool on its
    own); the learner's reward is the team's (+dt per evader still tracked after the step, see
    `vistrack.envs.tracking`) and its episode ends when every evader has escaped or at the limit.

    Args:
        evader: registry name(s) of the evaders' policy.
        teammates: registry name(s) for pursuer_1.. (only with n_pursuers > 1).
        render_mode: "human", "rgb_array" or None.
        **env_kwargs: `TrackingEnv` arguments (map, v_p, v_e, dt, max_cycles, ...).
    """

    def __init__(self, evader: PolicySpec = "random", teammates: PolicySpec = "greedy",
                 render_mode: str | None = None, **env_kwargs: Any) -> None:
        n = int(env_kwargs.get("n_pursuers", 1))
        mates = _pool(teammates, "teammates")
        pools = {f"pursuer_{i}": mates for i in range(1, n)}
        evs = _pool(evader, "evader")
        m = env_kwargs.get("n_evaders", 1)
        for k in range(m if isinstance(m, int) and m > 0 else 1):
            pools[f"evader_{k}"] = evs
        super().__init__("pursuer_0", pools, render_mode, **env_kwargs)
