"""The training wrappers and the observation scaling, without any learning."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from vistrack.baselines.sb3.single_agent import EvaderEnv, PursuerEnv  # noqa: E402
from vistrack.baselines.sb3.wrappers import (  # noqa: E402
    ActionGain,
    ActionRepeat,
    FiniteStarts,
    OcclusionShaping,
    finite_starts,
    gain_action,
)
from vistrack.policies.corner import solve  # noqa: E402
from vistrack.policies.starts import corner_game  # noqa: E402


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


@pytest.mark.parametrize("role, terminal", [("evader", "zero"), ("pursuer", "zero"), ("pursuer", "keep")])
def test_occlusion_shaping_is_potential_based(role, terminal):
    """The discounted shaping terms telescope to gamma^K Phi(s_K) - Phi(s0), with Phi = 0 after a
    termination ("zero": potential-based, the optimal policies are unchanged) or Phi of the
    final state ("keep"); checked on random walks that end both ways."""
    gamma = 0.97
    kw = {"map": "pillars", "n_rays": 4, "max_cycles": 150}

    def view():
        return EvaderEnv(pursuer="greedy", **kw) if role == "evader" else PursuerEnv(evader="to-corner", **kw)

    plain = view()
    shaped = OcclusionShaping(view(), weight=1.0 if role == "evader" else -1.0, gamma=gamma,
                              distance_weight=0.0 if role == "evader" else 0.5, terminal=terminal)
    rng = np.random.default_rng(0)
    endings = set()
    for seed in range(5, 11):
        shaped.reset(seed=seed)
        plain.reset(seed=seed)
        phi0 = shaped.potential()
        assert phi0 != 0.0
        total = 0.0
        for k in range(200):
            a = rng.uniform(-1, 1, size=2).astype(np.float32)
            _, r_s, term, trunc, _ = shaped.step(a)
            _, r_p, term_p, trunc_p, _ = plain.step(a)
            assert (term, trunc) == (term_p, trunc_p)
            total += gamma ** k * (r_s - r_p)
            if term or trunc:
                break
        endings.add("terminated" if term else "truncated")
        phi_end = 0.0 if term and terminal == "zero" else shaped.potential()
        assert total == pytest.approx(gamma ** (k + 1) * phi_end - phi0, abs=1e-9)
    if role == "pursuer":
        assert "terminated" in endings, "the random walk should lose LOS to to-corner from some start"
    with pytest.raises(ValueError, match="terminal"):
        OcclusionShaping(view(), weight=1.0, gamma=gamma, terminal="refund")


def test_finite_starts_have_finite_t_star():
    kw = {"map": "corner", "n_rays": 4}
    view = EvaderEnv(pursuer="corner", **kw)
    env = FiniteStarts(view, corner_game(view.env.map), 1.0, 0.8)
    for seed in range(5):
        env.reset(seed=seed)
        assert math.isfinite(env.t_star())
    starts = finite_starts(kw, [0, 1, 2])
    for s in starts.values():
        assert math.isfinite(solve(s["pursuer_0"], s["evader_0"], wedge_angle=math.pi / 2, v_e=0.8).time)


def test_configs_of_the_removed_sharded_vec_env_still_read():
    from vistrack.baselines.sb3.train_config import TrainConfig

    for old in ("auto", "sharded"):
        assert TrainConfig(role="evader", against=("random",), vec=old).vec == "dummy"


def test_observation_scale_follows_the_layout():
    from vistrack.baselines.sb3.adapters import observation_signature
    from vistrack.baselines.sb3.features import RELATIVE_SCALE, observation_scale

    sig = observation_signature({"map": "pillars", "n_rays": 4, "n_corners": 2}, "evader_0")
    scale = np.array(observation_scale(sig["layout"]))
    assert scale.shape == (sig["shape"][0],)
    np.testing.assert_array_equal(scale[:5], 1.0)                  # own position, velocity, time
    np.testing.assert_array_equal(scale[5:7], RELATIVE_SCALE)      # pursuer's relative position
    np.testing.assert_array_equal(scale[7:10], 1.0)                # its velocity and LOS flag
    np.testing.assert_array_equal(scale[10:], RELATIVE_SCALE)      # range scan and corners


def test_direction_features_are_unit_vectors_toward_the_opponent():
    import torch

    from vistrack.baselines.sb3.adapters import observation_signature
    from vistrack.baselines.sb3.features import ScaledObs, direction_indices, observation_scale

    kw = {"map": "pillars", "n_rays": 4, "n_corners": 2}
    sig = observation_signature(kw, "pursuer_0")
    (i,) = direction_indices(sig["layout"])
    view = PursuerEnv(evader="random", **kw)
    obs, _ = view.reset(seed=3)
    state = view.env.world_state()
    rel = np.asarray(state.positions["evader_0"]) - np.asarray(state.positions["pursuer_0"])
    extractor = ScaledObs(view.observation_space, observation_scale(sig["layout"]), directions=[i])
    feats = extractor(torch.as_tensor(obs[None])).numpy()[0]
    assert feats.shape == (sig["shape"][0] + 2,) == (extractor.features_dim,)
    np.testing.assert_allclose(feats[-2:], rel / np.linalg.norm(rel), atol=1e-5)
    np.testing.assert_allclose(feats[:-2], obs * np.array(observation_scale(sig["layout"])), rtol=1e-6)
    zero = extractor(torch.zeros(1, sig["shape"][0])).numpy()[0]
    assert np.all(np.isfinite(zero)) and np.all(zero[-2:] == 0)
    with pytest.raises(ValueError, match="directions"):
        ScaledObs(view.observation_space, observation_scale(sig["layout"]), directions=[sig["shape"][0] - 1])
