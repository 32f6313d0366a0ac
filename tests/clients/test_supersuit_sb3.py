"""SuperSuit + stable-baselines3 as PettingZoo's SB3 tutorial uses them: the parallel env as a
vectorised env, one PPO policy shared by every agent (role flag from agent_indicator_v0)."""

from __future__ import annotations

import numpy as np
import pytest

from tests.clients.needs import client
from vistrack.envs import tracking_v0

ss = client("supersuit")
client("stable_baselines3")
from stable_baselines3 import PPO  # noqa: E402
from stable_baselines3.common.vec_env import VecMonitor  # noqa: E402

# SuperSuit's vector env has no render_mode attribute; SB3 says so on wrapping
pytestmark = pytest.mark.filterwarnings("ignore:The `render_mode` attribute is not defined:UserWarning")

MAX_CYCLES = 50


def vec_env(n_copies: int = 2):
    env = tracking_v0.parallel_env(map="pillars", max_cycles=MAX_CYCLES)
    env = ss.agent_indicator_v0(env, type_only=True)  # appends the role one-hot: [pursuer, evader]
    vec = ss.pettingzoo_env_to_vec_env_v1(env)         # one vector slot per agent
    vec = ss.concat_vec_envs_v1(vec, n_copies, num_cpus=0, base_class="stable_baselines3")
    return VecMonitor(vec)


def test_agent_indicator_appends_the_role():
    env = ss.agent_indicator_v0(tracking_v0.parallel_env(map="pillars"), type_only=True)
    base = tracking_v0.parallel_env(map="pillars").observation_space("pursuer_0").shape[0]
    obs, _ = env.reset(seed=0)
    assert env.observation_space("evader_0").shape == (base + 2,)
    np.testing.assert_array_equal(obs["pursuer_0"][-2:], [1.0, 0.0])
    np.testing.assert_array_equal(obs["evader_0"][-2:], [0.0, 1.0])


def test_ppo_learns_on_the_vectorised_parallel_env():
    vec = vec_env()
    assert vec.num_envs == 2 * 2  # 2 copies x (pursuer_0, evader_0)
    model = PPO("MlpPolicy", vec, n_steps=64, batch_size=128, n_epochs=2, device="cpu")
    model.learn(total_timesteps=512)
    assert model.num_timesteps >= 512
    episodes = list(model.ep_info_buffer)
    assert len(episodes) >= 4, "episodes ended and the vector env reset itself"
    for ep in episodes:
        assert 1 <= ep["l"] <= MAX_CYCLES
        # zero-sum returns: a pursuer's return is the tracking time (steps that kept LOS) * dt
        assert -MAX_CYCLES * 0.05 - 1e-4 <= ep["r"] <= MAX_CYCLES * 0.05 + 1e-4
    obs = vec.reset()
    actions, _ = model.predict(obs, deterministic=True)
    assert actions.shape == (4, 2) and np.all(np.abs(actions) <= 1.0)
    vec.close()
