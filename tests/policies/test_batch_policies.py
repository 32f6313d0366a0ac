"""Batched policies are the scalar policies, world by world (`vistrack.policies.batch`).

* random states (hypothesis): the batched action of each world equals the scalar policy's action
  on ``state.world(i)`` exactly, on every built-in map;
* stateful policies from the same history: a batch env and B scalar envs played side by side
  from the same starts, with auto-resets, the reset mask (and without it: the episode safety net);
* every registered policy through `make_batch` (vectorised or the scalar-loop fallback, learned
  ones through their batched network within 1e-6).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.policies.batch_helpers import MAPS, play_side_by_side, random_state, scalar_actions
from vistrack.envs import BatchTrackingEnv
from vistrack.policies import make, make_batch, names
from vistrack.policies.batch import ScalarLoop, WorldEpisodes, episode_seed

VECTORISED = [("random", "pursuer_0"), ("random", "evader_0"), ("greedy", "pursuer_0"),
              ("keep-distance", "pursuer_0"), ("waypoints", "evader_0"), ("field-time", "pursuer_0"),
              ("field-distance", "pursuer_0"), ("corner", "pursuer_0"), ("to-corner", "evader_0"),
              ("tangent", "evader_0")]

_ENVS: dict[str, BatchTrackingEnv] = {}


def batch_env(map_key: str, b: int = 6) -> BatchTrackingEnv:
    key = f"{map_key}/{b}"
    if key not in _ENVS:
        _ENVS[key] = BatchTrackingEnv(b, **MAPS[map_key], n_rays=8)
        _ENVS[key].reset(seed=0)
    return _ENVS[key]


@pytest.mark.parametrize("name,agent", VECTORISED, ids=lambda x: str(x))
def test_vectorised_forms_are_vectorised(name: str, agent: str) -> None:
    assert make_batch(name, agent).vectorised


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(map_key=st.sampled_from(sorted(MAPS)), seed=st.integers(0, 2**31), world_seed=st.integers(0, 10**6),
       policy=st.sampled_from(VECTORISED))
def test_batched_equals_scalar_on_random_states(map_key: str, seed: int, world_seed: int,
                                                policy: tuple[str, str]) -> None:
    name, agent = policy
    env = batch_env(map_key)
    state = random_state(env, np.random.default_rng(seed))
    obs = np.random.default_rng(seed).uniform(-1, 1, (env.num_envs, 20)).astype(np.float32)
    pol = make_batch(name, agent)
    pol.reset(seed=world_seed)
    got = pol.act(obs, state)
    want = scalar_actions(name, agent, obs, state, [world_seed + i for i in range(env.num_envs)])
    assert got.dtype == np.float32 and got.shape == (env.num_envs, 2)
    np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize("map_key", ["pillars", "office", "random-3"])
@pytest.mark.parametrize("name,agent", [("field-time", "pursuer_0"), ("field-distance", "pursuer_0"),
                                        ("corner", "pursuer_0"), ("tangent", "evader_0")])
def test_many_worlds_share_one_exact_solve_and_equal_scalar(map_key: str, name: str, agent: str) -> None:
    """128 random worlds at once: the table's unsure cells of all of them go into one `solve_grid`
    call (hundreds of rows, every wedge angle of the map), and every world still gets exactly the
    scalar policy's action (which solves its own few rows alone)."""
    env = batch_env(map_key, 128)
    state = random_state(env, np.random.default_rng(17), visible_only=True)
    got = make_batch(name, agent).act(None, state)
    want = scalar_actions(name, agent, [None] * env.num_envs, state, [0] * env.num_envs)
    np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize("kwargs", [{"distance": 0.0}, {"distance": 3.5}])
def test_keep_distance_parameters_and_coincident_agents(kwargs: dict) -> None:
    env = batch_env("pillars")
    state = random_state(env, np.random.default_rng(1))
    pos = state.positions.copy()
    pos[0, 0] = pos[0, 1]  # pursuer on the evader: zero heading in both
    state = dataclasses.replace(state, positions=pos)
    for name in ("keep-distance", "greedy"):
        kw = kwargs if name == "keep-distance" else {}
        got = make_batch(name, "pursuer_0", **kw).act(None, state)
        want = scalar_actions(name, "pursuer_0", [None] * env.num_envs, state, [0] * env.num_envs, **kw)
        np.testing.assert_array_equal(got, want)
        assert not got[0].any()


@pytest.mark.parametrize("map_key", sorted(MAPS))
def test_stateful_policies_side_by_side(map_key: str) -> None:
    counts = play_side_by_side({"pursuer_0": "random", "evader_0": "waypoints"},
                               {**MAPS[map_key], "n_rays": 8, "max_cycles": 25}, b=4, seed=11, steps=60)
    assert counts["episodes_ended"] >= 4  # auto-resets happened: later episodes' seeds were checked


@pytest.mark.parametrize("map_key", ["pillars", "office", "random-3"])
@pytest.mark.parametrize("pursuer", ["field-time", "field-distance", "corner"])
def test_field_pursuers_side_by_side(map_key: str, pursuer: str) -> None:
    evader = {"office": "to-corner", "random-3": "tangent"}.get(map_key, "waypoints")
    counts = play_side_by_side({"pursuer_0": pursuer, "evader_0": evader},
                               {**MAPS[map_key], "n_rays": 8, "max_cycles": 30}, b=4, seed=3, steps=50)
    assert counts["episodes_ended"] >= 1


def test_corner_pursuer_on_the_corner_map_side_by_side() -> None:
    pol = make_batch("corner", "pursuer_0")
    for evader in ("to-corner", "tangent"):
        play_side_by_side({"pursuer_0": "corner", "evader_0": evader},
                          {**MAPS["corner-90"], "n_rays": 8, "max_cycles": 30}, b=3, seed=1, steps=40)
    pol.act(None, batch_env("corner-90", 6).world_state())
    assert pol.vectorised  # per-world plans as arrays there (see BatchCorner)
    pol.act(None, batch_env("pillars", 6).world_state())
    assert pol.vectorised
    tangent = make_batch("tangent", "evader_0")
    tangent.act(None, batch_env("corner-90", 6).world_state())
    assert tangent.vectorised  # one table test for all worlds, no scalar policy copies


@pytest.mark.parametrize("map_key", ["corner-30", "corner-90", "corner-150"])
def test_tangent_on_the_corner_map_equals_scalar_on_random_states(map_key: str) -> None:
    """Both branches of the corner map's tangent evader (the table sure of T* = inf, the exact
    solve) on 64 random worlds of each wedge, against the scalar policy world by world."""
    env = batch_env(map_key, 64)
    for seed in range(3):
        state = random_state(env, np.random.default_rng(100 + seed), visible_only=True)
        got = make_batch("tangent", "evader_0").act(None, state)
        want = scalar_actions("tangent", "evader_0", [None] * env.num_envs, state, [0] * env.num_envs)
        np.testing.assert_array_equal(got, want)


def test_batched_fields_report_their_fallback_per_world() -> None:
    env = batch_env("pillars")
    state = random_state(env, np.random.default_rng(3), visible_only=True)
    pol = make_batch("field-time", "pursuer_0")
    pol.act(None, state)
    want = []
    for i in range(env.num_envs):
        p = make("field-time", "pursuer_0")
        p.act(None, state.world(i))
        want.append(p.last_fallback)
    np.testing.assert_array_equal(pol.last_fallback, want)


@pytest.mark.parametrize("lineup", [{"pursuer_0": "greedy", "evader_0": "random"},
                                    {"pursuer_0": "keep-distance", "evader_0": "waypoints"}], ids=str)
@pytest.mark.parametrize("use_mask", [True, False], ids=["mask", "safety-net"])
def test_side_by_side_with_and_without_mask(lineup: dict, use_mask: bool) -> None:
    counts = play_side_by_side(lineup, {"map": "pillars", "n_rays": 8, "max_cycles": 20}, b=3, seed=5,
                               steps=45, use_mask=use_mask)
    assert counts["episodes_ended"] >= 3


def test_waypoints_given_path_and_two_pursuers() -> None:
    play_side_by_side({"pursuer_0": "greedy", "pursuer_1": "keep-distance", "evader_0": "waypoints"},
                      {"map": "office", "n_rays": 8, "max_cycles": 30, "n_pursuers": 2}, b=3, seed=2, steps=40,
                      kwargs={"evader_0": {"waypoints": [(-5.0, -4.0), (5.0, 4.0), (0.0, 0.0)]}})


def test_frozen_worlds_get_zeros_and_keep_their_memory() -> None:
    env = BatchTrackingEnv(4, map="pillars", n_rays=8, autoreset=False)
    obs, _ = env.reset(seed=0)
    pol = make_batch("random", "evader_0")
    pol.reset(seed=0)
    state = env.world_state()
    state = dataclasses.replace(state, done=np.array([False, True, False, False]))
    got = pol.act(obs["evader_0"], state)
    assert not got[1].any()
    again = pol.act(obs["evader_0"], dataclasses.replace(state, done=np.zeros(4, dtype=bool)))
    first = [np.random.default_rng(i).uniform(-1, 1, 2).astype(np.float32) for i in range(4)]
    np.testing.assert_array_equal(again[1], first[1])  # world 1's stream did not advance while frozen


def test_reset_mask_reseeds_only_masked_worlds() -> None:
    env = batch_env("pillars", 3)
    state = env.world_state()
    pol = make_batch("random", "pursuer_0")
    pol.reset(seed=7)
    pol.act(None, state)
    pol.reset(mask=np.array([False, True, False]))
    got = pol.act(None, state)
    rng0, rng2 = np.random.default_rng(7), np.random.default_rng(9)
    rng0.uniform(-1, 1, 2), rng2.uniform(-1, 1, 2)
    np.testing.assert_array_equal(got[0], rng0.uniform(-1, 1, 2).astype(np.float32))
    np.testing.assert_array_equal(got[1], np.random.default_rng(episode_seed(8, 1)).uniform(-1, 1, 2).astype(np.float32))
    np.testing.assert_array_equal(got[2], rng2.uniform(-1, 1, 2).astype(np.float32))


def test_episode_seeds_are_independent_of_batch_size() -> None:
    seeds = {episode_seed(s, k) for s in range(50) for k in range(4)}
    assert len(seeds) == 200 and episode_seed(12, 0) == 12
    small, big = WorldEpisodes(), WorldEpisodes()
    small.reset(seed=3)
    big.reset(seed=3)
    s_small = dataclasses.replace(batch_env("pillars", 3).world_state())
    s_big = batch_env("pillars", 6).world_state()
    assert small.starts(s_small)[1] == big.starts(s_big)[1][:3]


def test_bad_inputs_raise_one_clear_error() -> None:
    pol = make_batch("random", "pursuer_0")
    with pytest.raises(ValueError, match="mask must be a"):
        pol.reset(mask=np.zeros(3))
    with pytest.raises(ValueError, match="seed must be"):
        pol.reset(seed=[1, -2])
    pol.reset(seed=[1, 2])
    with pytest.raises(ValueError, match="the state has 6 worlds, the policy plays 2"):
        pol.act(None, batch_env("pillars").world_state())
    with pytest.raises(ValueError, match="obs must have 6 rows"):
        make_batch("greedy", "pursuer_0").act(np.zeros((2, 3)), batch_env("pillars").world_state())
    with pytest.raises(ValueError, match="distance must be"):
        make_batch("keep-distance", "pursuer_0", distance=-1.0)
    with pytest.raises(ValueError, match="unknown pursuer policy"):
        make_batch("nope", "pursuer_0")
    with pytest.raises(ValueError, match="batch has agents"):
        make_batch("greedy", "pursuer_3").act(None, batch_env("pillars").world_state())


@pytest.mark.slow
@pytest.mark.parametrize("role", ["pursuer", "evader"])
def test_every_registered_policy_through_make_batch(role: str) -> None:
    import vistrack.baselines  # noqa: F401  (registers the learned policies)
    from vistrack.baselines.layouts import shipped_layouts

    agent = f"{role}_0"
    env = batch_env("pillars", 4)
    layouts = shipped_layouts()
    for name in names(role):
        n, m = layouts.get(name, (1, 1))  # a team-trained model plays in its team layout
        env_full = BatchTrackingEnv(4, map="pillars", n_pursuers=n, n_evaders=m)  # the models' observation layout
        obs, _ = env_full.reset(seed=4)
        pol = make_batch(name, agent)
        pol.reset(seed=4)
        state = env_full.world_state()
        got = pol.act(obs[agent], state)
        want = scalar_actions(name, agent, obs[agent], state, [4 + i for i in range(4)])
        learned = name.startswith("ppo-")
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-6 if learned else 0, err_msg=name)
        if learned:
            assert pol.vectorised, name
        assert isinstance(pol, ScalarLoop) != pol.vectorised
    del env


def test_make_batch_takes_a_policy_object() -> None:
    env = batch_env("pillars")
    proto = make("greedy", "pursuer_0")
    np.testing.assert_array_equal(make_batch(proto, "pursuer_0").act(None, env.world_state()),
                                  make_batch("greedy", "pursuer_0").act(None, env.world_state()))
    with pytest.raises(ValueError, match="drives 'pursuer_0'"):
        make_batch(proto, "pursuer_1")


def test_batched_fields_on_the_big_indexed_map() -> None:
    env = BatchTrackingEnv(3, map="random", map_seed=3, n_obstacles=500, n_rays=8)
    env.reset(seed=2)
    state = env.world_state()
    for name in ("field-time", "corner"):
        got = make_batch(name, "pursuer_0").act(None, state)
        want = scalar_actions(name, "pursuer_0", [None] * 3, state, [0, 1, 2])
        np.testing.assert_array_equal(got, want)


@pytest.mark.slow
def test_learned_policy_batches_through_one_forward_pass_over_steps() -> None:
    """A shipped model with its action repeat and gain: per world the scalar SB3Policy's actions over
    a run with auto-resets (both fed the batch's own states), within float32 roundoff."""
    import vistrack.baselines  # noqa: F401  (registers the learned policies)

    env = BatchTrackingEnv(4, map="pillars", max_cycles=12)
    obs, _ = env.reset(seed=1)
    name, agent = "ppo-pursuer-population", "pursuer_0"
    pol = make_batch(name, agent)
    pol.reset(seed=1)
    scalar = [make(name, agent) for _ in range(4)]
    for i, p in enumerate(scalar):
        p.reset(1 + i)
    assert pol.vectorised and getattr(scalar[0], "action_repeat", 1) >= 1
    for _ in range(30):
        state = env.world_state()
        got = pol.act(obs[agent], state)
        want = np.array([p.act(obs[agent][i], state.world(i)) for i, p in enumerate(scalar)])
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-6)
        obs, _, _, _, infos = env.step({agent: got, "evader_0": np.full((4, 2), 0.3)})
        pol.reset(mask=infos[agent]["_final"])
        for i in np.flatnonzero(infos[agent]["_final"]):
            scalar[i].reset(0)
