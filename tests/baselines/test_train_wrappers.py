"""The training wrappers, the observation scaling and ShardedVecEnv, without any learning."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from vistrack.baselines.single_agent import EvaderEnv, PursuerEnv  # noqa: E402
from vistrack.baselines.wrappers import (  # noqa: E402
    ActionGain,
    ActionRepeat,
    FiniteStarts,
    OcclusionShaping,
    finite_starts,
    gain_action,
)
from vistrack.policies.corner import solve  # noqa: E402


def test_gain_action_keeps_direction_inside_the_unit_disc():
    np.testing.assert_allclose(gain_action([0.1, 0.0], 4.0), [0.4, 0.0], rtol=1e-6)
    out = gain_action([0.5, 0.5], 4.0)
    np.testing.assert_allclose(out, [math.sqrt(0.5)] * 2, rtol=1e-6)
    assert out.dtype == np.float32
    with pytest.raises(ValueError, match="action_gain"):
        ActionGain(EvaderEnv(pursuer="random", map="pillars", n_rays=4), 0.0)


def test_action_repeat_sums_rewards_and_stops_at_the_end():
    env = ActionRepeat(EvaderEnv(pursuer="greedy", map="pillars", n_rays=4, max_cycles=10), 4)
    env.reset(seed=0)
    rewards, ends = [], 0
    for _ in range(3):
        _, r, term, trunc, _ = env.step(np.zeros(2, dtype=np.float32))
        rewards.append(r)
        if term or trunc:
            ends += 1
            break
    # 10 env steps = 4 + 4 + 2: the third decision is truncated after 2 steps
    assert ends == 1 and rewards[:2] == pytest.approx([-0.2, -0.2]) and rewards[2] == pytest.approx(-0.1)
    with pytest.raises(ValueError, match="action_repeat"):
        ActionRepeat(env, 0)


@pytest.mark.parametrize("role", ["evader", "pursuer"])
def test_occlusion_shaping_is_potential_based(role):
    """The discounted shaping terms telescope to gamma^K Phi(s_K) - Phi(s0) (Phi = 0 after a
    termination): a potential-based shaping, so the optimal policies are unchanged."""
    gamma = 0.97
    kw = {"map": "pillars", "n_rays": 4, "max_cycles": 150}

    def view():
        return EvaderEnv(pursuer="greedy", **kw) if role == "evader" else PursuerEnv(evader="to-corner", **kw)

    plain = view()
    shaped = OcclusionShaping(view(), weight=1.0 if role == "evader" else -1.0, gamma=gamma,
                              distance_weight=0.0 if role == "evader" else 0.5)
    shaped.reset(seed=5)
    plain.reset(seed=5)
    phi0 = shaped.potential()
    assert phi0 != 0.0
    rng = np.random.default_rng(0)
    total = 0.0
    for k in range(200):
        a = rng.uniform(-1, 1, size=2).astype(np.float32)
        _, r_s, term, trunc, _ = shaped.step(a)
        _, r_p, term_p, trunc_p, _ = plain.step(a)
        assert (term, trunc) == (term_p, trunc_p)
        total += gamma ** k * (r_s - r_p)
        if term or trunc:
            break
    phi_end = 0.0 if term else shaped.potential()
    assert total == pytest.approx(gamma ** (k + 1) * phi_end - phi0, abs=1e-9)


def test_finite_starts_have_finite_t_star():
    kw = {"map": "corner", "n_rays": 4}
    env = FiniteStarts(EvaderEnv(pursuer="corner", **kw), math.pi / 2, 1.0, 0.8)
    for seed in range(5):
        env.reset(seed=seed)
        assert math.isfinite(env.t_star())
    starts = finite_starts(kw, [0, 1, 2])
    for s in starts.values():
        assert math.isfinite(solve(s["pursuer_0"], s["evader_0"], wedge_angle=math.pi / 2, v_e=0.8).time)


def test_sharded_vec_env_proxies_attributes_and_methods():
    from vistrack.baselines.vec import ShardedVecEnv

    def make_env() -> EvaderEnv:
        return EvaderEnv(pursuer="random", map="pillars", n_rays=4)

    venv = ShardedVecEnv([make_env] * 3, workers=2)
    try:
        venv.seed(7)
        obs = venv.reset()
        assert obs.shape == (3, 5 + 5 + 4 + 8)
        assert venv.get_attr("learner") == ["evader_0"] * 3
        assert venv.get_attr("learner", indices=[2]) == ["evader_0"]
        venv.set_attr("render_mode", None, indices=[0, 2])
        assert venv.env_is_wrapped(ActionRepeat) == [False] * 3
        assert len(venv.env_method("world_state")) == 3
        obs, rewards, dones, infos = venv.step(np.zeros((3, 2), dtype=np.float32))
        assert obs.shape == (3, 22) and rewards.shape == (3,) and len(infos) == 3
    finally:
        venv.close()


def test_observation_scale_follows_the_layout():
    from vistrack.baselines.adapters import observation_signature
    from vistrack.baselines.features import RELATIVE_SCALE, observation_scale

    sig = observation_signature({"map": "pillars", "n_rays": 4, "n_corners": 2}, "evader_0")
    scale = np.array(observation_scale(sig["layout"]))
    assert scale.shape == (sig["shape"][0],)
    np.testing.assert_array_equal(scale[:5], 1.0)                  # own position, velocity, time
    np.testing.assert_array_equal(scale[5:7], RELATIVE_SCALE)      # pursuer's relative position
    np.testing.assert_array_equal(scale[7:10], 1.0)                # its velocity and LOS flag
    np.testing.assert_array_equal(scale[10:], RELATIVE_SCALE)      # range scan and corners
