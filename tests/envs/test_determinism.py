"""Same seed, same actions -> bit-identical 500-step rollouts; a pickled env continues identically."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
from gymnasium.utils.env_checker import data_equivalence


def rollout_actions(env, seed: int, steps: int):
    rng = np.random.default_rng(seed + 100)
    return [{a: rng.uniform(-1, 1, 2).astype(np.float32) for a in env.possible_agents} for _ in range(steps)]


@pytest.mark.parametrize("map_name", ["pillars", "office"])
def test_same_seed_same_rollout_for_500_steps(make_env, seed, map_name):  # seed: conftest fixture
    a, b = make_env(map=map_name, max_cycles=500), make_env(map=map_name, max_cycles=500)
    assert data_equivalence(a.reset(seed=seed), b.reset(seed=seed), exact=True)
    steps = 0
    for acts in rollout_actions(a, seed, 500):
        if not a.agents:  # LOS broke: start the next episode from the continuing RNG stream
            assert data_equivalence(a.reset(), b.reset(), exact=True)
        out_a = a.step({k: acts[k] for k in a.agents})
        out_b = b.step({k: acts[k] for k in b.agents})
        assert data_equivalence(out_a, out_b, exact=True)
        assert data_equivalence(a.state(), b.state(), exact=True)
        steps += 1
    assert steps == 500


def test_different_seeds_differ(make_env):
    a, b = make_env(), make_env()
    assert not data_equivalence(a.reset(seed=0)[0], b.reset(seed=1)[0])


@pytest.mark.parametrize("render_mode", [None, "rgb_array"])
def test_pickle_round_trip_mid_episode(make_env, render_mode):
    env = make_env(map="office", render_mode=render_mode, max_cycles=400)
    env.reset(seed=5)
    acts = rollout_actions(env, 5, 200)
    for act in acts[:50]:
        if env.agents:
            env.step({k: act[k] for k in env.agents})
    if render_mode:
        env.render()  # a live pygame renderer must not break pickling
    clone = pickle.loads(pickle.dumps(env))
    assert data_equivalence(clone.state(), env.state(), exact=True)
    for act in acts[50:]:
        if not env.agents:
            assert data_equivalence(env.reset(), clone.reset(), exact=True)
        assert data_equivalence(env.step({k: act[k] for k in env.agents}),
                                clone.step({k: act[k] for k in clone.agents}), exact=True)
    if render_mode:
        assert clone.render().shape == env.render().shape
