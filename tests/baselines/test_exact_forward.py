"""`exact_forward`: a learned actor gives the same action for a row whatever the batch around it,
so the scalar `SB3Policy` and its batched form agree bit for bit, and batched episodes of learned
line-ups equal the scalar path's. Independent check of the arithmetic: torch's own forward
(`model.predict`), to float32 roundoff."""

from __future__ import annotations

import numpy as np
import pytest
import torch

import vistrack.baselines  # noqa: F401  (registers the learned policies)
from vistrack.baselines.sb3.exact_forward import compile_actor
from vistrack.envs.batch import BatchTrackingEnv
from vistrack.policies import make, make_batch
from vistrack.policies.play import play
from vistrack.policies.play_batch import exact_batch, play_batch
from vistrack.policies.starts import sample_starts

torch.set_num_threads(1)
SHIPPED = [("ppo-evader-greedy", "evader_0"), ("ppo-pursuer-population", "pursuer_0")]


@pytest.mark.parametrize("name, agent", SHIPPED)
def test_a_row_is_the_same_alone_in_any_batch_and_at_any_place(name: str, agent: str) -> None:
    policy = make(name, agent)
    actor = policy.exact_actor()
    assert actor is not None
    d = policy.model.observation_space.shape[0]
    x = np.random.default_rng(1).uniform(-1.2, 1.2, size=(257, d)).astype(np.float32)
    full = actor(x)
    alone = np.stack([actor(x[i:i + 1])[0] for i in range(len(x))])
    assert np.array_equal(full, alone)
    perm = np.random.default_rng(2).permutation(len(x))
    assert np.array_equal(actor(x[perm]), full[perm])
    for b in (2, 3, 7, 64):
        assert np.array_equal(actor(x[:b]), full[:b])
    want, _ = policy.model.predict(x, deterministic=True)  # torch float32: the same up to roundoff
    np.testing.assert_allclose(full, want, rtol=0, atol=1e-5)


def test_the_actor_follows_weights_changed_in_place() -> None:
    policy = make("ppo-evader-greedy", "evader_0")
    actor = policy.exact_actor()
    x = np.random.default_rng(3).uniform(-1, 1, size=(5, 34)).astype(np.float32)
    before = actor(x)
    with torch.no_grad():
        policy.model.policy.action_net.bias.add_(0.25)  # an optimiser step is in place too
    after = actor(x)
    assert not np.array_equal(before, after)
    assert np.array_equal(after, compile_actor(policy.model)(x))
    want, _ = policy.model.predict(x, deterministic=True)
    np.testing.assert_allclose(after, want, rtol=0, atol=1e-5)


def test_unsupported_models_keep_predict_and_stay_off_the_exact_batch() -> None:
    policy = make("ppo-evader-greedy", "evader_0")
    assert compile_actor(policy.model, deterministic=False) is None
    policy.model.policy.mlp_extractor.policy_net.append(torch.nn.Dropout(0.0))  # not a supported layer
    policy._exact = compile_actor(policy.model)
    assert policy._exact is None
    batched = make_batch(policy, "evader_0")
    assert batched.vectorised and not batched.matches_scalar and not exact_batch(batched)
    assert exact_batch(make_batch("ppo-evader-greedy", "evader_0"))


@pytest.mark.parametrize("name, agent", SHIPPED)
def test_scalar_and_batched_learned_policy_agree_bit_for_bit_over_steps(name: str, agent: str) -> None:
    env = BatchTrackingEnv(5, map="pillars", max_cycles=13)
    obs, _ = env.reset(seed=2)
    pol = make_batch(name, agent)
    pol.reset(seed=2)
    scalar = [make(name, agent) for _ in range(5)]
    for i, p in enumerate(scalar):
        p.reset(2 + i)
    other = "evader_0" if agent == "pursuer_0" else "pursuer_0"
    for _ in range(40):
        state = env.world_state()
        got = pol.act(obs[agent], state)
        want = np.array([p.act(obs[agent][i], state.world(i)) for i, p in enumerate(scalar)])
        assert np.array_equal(got, want)
        obs, _, _, _, infos = env.step({agent: got, other: np.full((5, 2), -0.4)})
        pol.reset(mask=infos[agent]["_final"])
        for i in np.flatnonzero(infos[agent]["_final"]):
            scalar[i].reset(0)


@pytest.mark.parametrize("pursuer, evader, map_name", [("greedy", "ppo-evader-greedy", "pillars"),
                                                       ("ppo-pursuer-population", "to-corner", "office"),
                                                       ("ppo-pursuer-population", "ppo-evader-field-time", "pillars")])
def test_learned_episodes_on_the_batch_equal_the_scalar_path(pursuer: str, evader: str, map_name: str) -> None:
    env = {"map": map_name, "max_cycles": 200}
    seeds = [0, 5, 2, 7, 7, 11]
    lineup = {"pursuer_0": pursuer, "evader_0": evader}
    starts = sample_starts(env, seeds)
    scalar = [r.to_row() for r in play(lineup, seeds, env_kwargs=env, starts=starts)]
    batch = [r.to_row() for r in play_batch(lineup, seeds, env_kwargs=env, starts=starts)]
    assert batch == scalar


@pytest.mark.parametrize("directions", [(), (5,)])
def test_sightline_features_compile_and_match_predict(directions) -> None:
    """A model with sight-line features (`ScaledObs(sightline=...)`, with and without direction
    features): the compiled actor equals torch's forward to roundoff, row by row in any batch."""
    from stable_baselines3 import PPO

    from vistrack.baselines import make_vec_env
    from vistrack.baselines.sb3 import exact_forward, features
    from vistrack.baselines.sb3.adapters import observation_signature
    from vistrack.baselines.sb3.features import ScaledObs, observation_scale, sightline_indices

    assert exact_forward.RELATIVE_SCALE == features.RELATIVE_SCALE
    venv = make_vec_env("evader", "greedy", 2, map="pillars")
    layout = observation_signature({"map": "pillars"}, "evader_0")["layout"]
    kwargs = {"features_extractor_class": ScaledObs, "net_arch": [32, 32],
              "features_extractor_kwargs": {"scale": observation_scale(layout), "directions": list(directions),
                                            "sightline": sightline_indices(layout)}}
    model = PPO("MlpPolicy", venv, policy_kwargs=kwargs, device="cpu", seed=0, n_steps=8, batch_size=8)
    with torch.no_grad():  # weights of order 1 so that every feature moves the action
        for p in model.policy.parameters():
            p.normal_(0.0, 0.5)
    actor = compile_actor(model)
    assert actor is not None
    rng = np.random.default_rng(4)
    x = rng.uniform(-0.6, 0.6, size=(200, 34)).astype(np.float32)
    x[:3, 5:7] = 0.0      # the opponent on top of the learner: |r| clamped
    x[3:6, 26:34] = 0.0   # vertices at the learner: |c| clamped
    want, _ = model.predict(x, deterministic=True)
    got = actor(x)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-5)
    assert np.array_equal(np.stack([actor(x[i:i + 1])[0] for i in range(len(x))]), got)
    assert np.abs(want).max() > 0.1 and not np.allclose(want, want[0])  # the check can fail


def test_a_model_with_features_the_kernel_lacks_is_not_compiled() -> None:
    """An extractor whose feature count the kernel does not make keeps `predict`: a compiled
    actor would read the first layer's weights misaligned."""
    policy = make("ppo-evader-greedy", "evader_0")  # the check by count: a widened first layer is refused
    first = policy.model.policy.mlp_extractor.policy_net[0]
    policy.model.policy.mlp_extractor.policy_net[0] = torch.nn.Linear(first.in_features + 5, first.out_features)
    assert compile_actor(policy.model) is None
