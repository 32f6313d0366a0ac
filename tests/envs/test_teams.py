"""Several evaders (``n_evaders``): PettingZoo conformance, and every rule of the team game
checked step by step against an independent replay (shapely sight, own bookkeeping)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test

from tests.envs.exact_sight import sees as reference_sees
from vistrack.envs import BatchTrackingEnv, ConfigError, tracking_v0
from vistrack.envs.tracking import TrackingEnv

TEAMS = [(2, 1), (1, 2), (3, 2)]
FAST = {"map": "office", "v_e": 2.5, "v_p": 0.3}  # random evaders escape often: agents leave mid-episode


@pytest.mark.parametrize(("n", "m"), TEAMS)
def test_pettingzoo_parallel_api_and_seed(n, m):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # PettingZoo reports API slips as warnings
        parallel_api_test(tracking_v0.parallel_env(n_pursuers=n, n_evaders=m, n_rays=8, **FAST), num_cycles=300)
    parallel_seed_test(lambda: tracking_v0.parallel_env(n_pursuers=n, n_evaders=m, n_rays=8, **FAST),
                       num_cycles=300)


@pytest.mark.parametrize(("n", "m"), TEAMS)
def test_pettingzoo_aec_api(n, m):
    api_test(tracking_v0.env(n_pursuers=n, n_evaders=m, n_rays=8, **FAST), num_cycles=300)


def test_agents_spaces_and_layout():
    env = TrackingEnv(map="pillars", n_pursuers=3, n_evaders=2, n_rays=8, n_corners=3)
    assert env.possible_agents == ["pursuer_0", "pursuer_1", "pursuer_2", "evader_0", "evader_1"]
    a_count = 5
    dim = 5 + 5 * (a_count - 1) + 8 + 2 * 3
    assert all(env.observation_space(a).shape == (dim,) for a in env.possible_agents)
    assert env.state_space.shape == (4 * a_count + 1 + 3 * 2,)
    obs, _ = env.reset(seed=3)
    ws = env.world_state()
    scale = env._world.scale
    p0, e0, e1, p1 = (ws.positions[a] for a in ("pursuer_0", "evader_0", "evader_1", "pursuer_1"))
    # a pursuer sees the evaders first, then the other pursuers; an evader the pursuers, then the others
    np.testing.assert_allclose(obs["pursuer_0"][5:7], (e0 - p0) / scale, atol=1e-6)
    np.testing.assert_allclose(obs["pursuer_0"][10:12], (e1 - p0) / scale, atol=1e-6)
    np.testing.assert_allclose(obs["pursuer_0"][15:17], (p1 - p0) / scale, atol=1e-6)
    np.testing.assert_allclose(obs["evader_0"][20:22], (e1 - e0) / scale, atol=1e-6)
    np.testing.assert_allclose(obs["evader_1"][20:22], (e0 - e1) / scale, atol=1e-6)
    polys = list(env.map.obstacles)
    state = env.state()
    flags = state[4 * a_count + 1:].reshape(3, 2)
    for i in range(3):
        for k in range(2):
            want = reference_sees(ws.positions[f"pursuer_{i}"], ws.positions[f"evader_{k}"], polys)
            assert flags[i, k] == want and ws.sees[(f"pursuer_{i}", f"evader_{k}")] == want


def replay_check(env: TrackingEnv, seed: int, rng: np.random.Generator) -> int:
    """Play random actions (each evader runs in one random direction per episode, so that it
    gets away) and check every rule against shapely sight and own bookkeeping.

    Returns how many evaders left before the end (so callers can insist that some did).
    """
    n, m = env.config.n_pursuers, env.config.n_evaders
    dt, polys = env.config.dt, list(env.map.obstacles)
    evs = [f"evader_{k}" for k in range(m)]
    env.reset(seed=seed)
    heading = {e: rng.uniform(-1, 1, 2) for e in evs}
    live = set(evs)
    tracked = dict.fromkeys(evs, 0)
    frozen: dict[str, np.ndarray] = {}
    left_early = 0
    step = 0
    while env.agents:
        agents = list(env.agents)
        assert set(agents) == {f"pursuer_{i}" for i in range(n)} | live
        _, rew, term, trunc, infos = env.step({a: heading[a] if a in heading else rng.uniform(-1, 1, 2)
                                               for a in agents})
        step += 1
        ws = env.world_state()
        for e, p in frozen.items():  # an escaped evader's body stays where it escaped
            np.testing.assert_array_equal(ws.positions[e], p)
        seen = {e: any(reference_sees(ws.positions[f"pursuer_{i}"], ws.positions[e], polys) for i in range(n))
                for e in live}
        gone = {e for e in live if not seen[e]}
        for e in live:
            assert term[e] == (e in gone), (seed, step, e)
            assert rew[e] == (0.0 if e in gone else -dt)
            tracked[e] += int(seen[e])
        all_gone = gone == live
        limit = step >= env.config.max_cycles
        for i in range(n):
            a = f"pursuer_{i}"
            assert rew[a] == pytest.approx(dt * sum(seen.values()), abs=1e-12)
            assert term[a] == all_gone and trunc[a] == (limit and not all_gone)
        for e in live - gone:
            assert trunc[e] == limit
        times = infos["pursuer_0"]["tracked_times"] if m > 1 else None
        if times is not None:
            np.testing.assert_allclose(times, [tracked[e] * dt for e in evs], atol=1e-12)
            assert list(infos["pursuer_0"]["escaped"]) == [e not in live or e in gone for e in evs]
        for e in gone:
            frozen[e] = ws.positions[e].copy()
            if m > 1:
                np.testing.assert_array_equal(infos[e]["broke_at"], ws.positions[e])
        if gone and not all_gone and not limit:
            left_early += len(gone)
        live -= gone
        assert (not env.agents) == (not live or limit)
        assert set(ws.escaped) == set(evs) - live
    return left_early


@pytest.mark.parametrize(("n", "m"), [(1, 2), (3, 2), (2, 3)])
def test_evaders_leave_when_hidden_from_every_pursuer(n, m):
    env = TrackingEnv(n_pursuers=n, n_evaders=m, max_cycles=150, **FAST)
    rng = np.random.default_rng(7)
    left = sum(replay_check(env, seed, rng) for seed in range(8))
    assert left > 0  # the check saw evaders leave while others stayed


def test_one_evader_is_the_same_game():
    env = TrackingEnv(n_pursuers=2, max_cycles=150, **FAST)
    rng = np.random.default_rng(1)
    for seed in range(4):
        replay_check(env, seed, rng)
    _, infos = env.reset(seed=0)
    assert set(infos["evader_0"]) == {"visible", "time", "winner", "broke_at"}  # the old schema


def test_sparse_rewards_are_zero_sum_per_evader():
    env = TrackingEnv(n_pursuers=1, n_evaders=3, reward="sparse", max_cycles=120, **FAST)
    rng = np.random.default_rng(3)
    for seed in range(6):
        env.reset(seed=seed)
        total = dict.fromkeys(env.possible_agents, 0.0)
        while env.agents:
            _, rew, term, trunc, _ = env.step({a: rng.uniform(-1, 1, 2) for a in env.agents})
            ev = sum(r for a, r in rew.items() if a.startswith("evader"))
            assert rew["pursuer_0"] == -ev
            for a, r in rew.items():
                total[a] += r
                if a.startswith("evader"):
                    assert r == (1.0 if term[a] else -1.0 if trunc[a] else 0.0)
        assert all(total[f"evader_{k}"] in (1.0, -1.0) for k in range(3))


def test_reset_options_and_errors():
    env = TrackingEnv(map="pillars", n_pursuers=1, n_evaders=2)
    env.reset(options={"pursuer_0": (1.0, 1.0), "evader_0": (2.0, 1.0), "evader_1": (1.0, 2.0)})
    np.testing.assert_array_equal(env.world_state().positions["evader_1"], [1.0, 2.0])
    with pytest.raises(ValueError, match="does not see evader_1"):
        env.reset(options={"pursuer_0": (1.0, 1.0), "evader_0": (2.0, 1.0), "evader_1": (5.0, 5.2)})
    env.reset(seed=0)
    with pytest.raises(ValueError, match="no action for evader_1"):
        env.step({"pursuer_0": [0, 0], "evader_0": [0, 0]})
    with pytest.raises(ConfigError, match="n_evaders"):
        TrackingEnv(n_evaders=0)


def test_render_n_by_m():
    env = TrackingEnv(n_pursuers=3, n_evaders=2, render_mode="rgb_array", max_cycles=60, **FAST)
    env.reset(seed=2)
    frames = [env.render()]
    rng = np.random.default_rng(0)
    while env.agents:
        env.step({a: rng.uniform(-1, 1, 2) for a in env.agents})
        frames.append(env.render())
    assert all(f.shape == frames[0].shape and f.dtype == np.uint8 for f in frames)
    evader_red = [(f[..., 0] > 180) & (f[..., 1] < 90) & (f[..., 2] < 90) for f in frames]
    assert evader_red[0].sum() > 0


def test_reset_infos_have_the_team_schema():
    """The fixed info schema holds from reset() on with several evaders too (it lacked the team
    keys at reset), in the scalar env and the batch alike."""
    env = TrackingEnv(map="pillars", n_pursuers=2, n_evaders=2)
    _, at_reset = env.reset(seed=1)
    _, _, _, _, at_step = env.step({a: np.zeros(2) for a in env.agents})
    for a in env.possible_agents:
        assert at_reset[a].keys() == at_step[a].keys() == {"visible", "time", "winner", "broke_at",
                                                          "tracked_times", "escaped"}
        assert {k: type(v) for k, v in at_reset[a].items()} == {k: type(v) for k, v in at_step[a].items()}
    batch = BatchTrackingEnv(2, map="pillars", n_pursuers=2, n_evaders=2)
    _, b_reset = batch.reset(seed=1)
    for a in env.possible_agents:
        assert b_reset[a].keys() == at_reset[a].keys()
        np.testing.assert_array_equal(b_reset[a]["tracked_times"], np.zeros((2, 2)))
