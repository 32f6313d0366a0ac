"""BatchTrackingEnv's interface: seeding streams, options, bad input, freezing, state, pickling."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
from gymnasium.utils import seeding

from vistrack.envs import BatchTrackingEnv, BatchWorldState
from vistrack.envs.batch.rng import PCG64Streams
from vistrack.envs.tracking import TrackingEnv

STILL = np.zeros(2)


def still(env, b):
    return {a: np.zeros((b, 2)) for a in env.possible_agents}


def test_streams_are_numpys_pcg64():
    streams = PCG64Streams([3 + i for i in range(20)])
    gens = [seeding.np_random(3 + i)[0] for i in range(20)]
    rng = np.random.default_rng(0)
    lo, hi = np.array([0.1, -3.0]), np.array([19.9, 4.0])
    for _ in range(100):
        rows = np.flatnonzero(rng.random(20) < 0.4)
        ref = np.array([gens[r].uniform(lo, hi) for r in rows]).reshape(-1, 2)
        np.testing.assert_array_equal(streams.uniform(rows, lo, hi), ref)


def test_world_i_starts_as_the_scalar_env_seeded_seed_plus_i():
    """...and does not depend on how many worlds share the batch."""
    small, big = BatchTrackingEnv(3, map="office"), BatchTrackingEnv(8, map="office")
    obs_s, _ = small.reset(seed=40)
    obs_b, _ = big.reset(seed=40)
    for i in range(3):
        ref, _ = TrackingEnv(map="office").reset(seed=40 + i)
        for a in small.possible_agents:
            np.testing.assert_array_equal(obs_s[a][i], ref[a])
            np.testing.assert_array_equal(obs_b[a][i], ref[a])
    seeds = [5, 9, 2]
    obs, _ = small.reset(seed=seeds)
    for i, s in enumerate(seeds):
        np.testing.assert_array_equal(obs["evader_0"][i], TrackingEnv(map="office").reset(seed=s)[0]["evader_0"])
    a, b = BatchTrackingEnv(2), BatchTrackingEnv(2)
    assert not np.array_equal(a.reset()[0]["evader_0"], b.reset()[0]["evader_0"])  # fresh entropy


def test_options_place_every_world_and_name_the_bad_one():
    env = BatchTrackingEnv(4, map="pillars")
    p = np.array([[1.0, 1.0], [2.0, 1.0], [1.0, 2.0], [3.0, 1.0]])
    env.reset(seed=0, options={"pursuer_0": p, "evader": (2.0, 1.5)})
    s = env.world_state()
    np.testing.assert_array_equal(s.positions[:, 0], p)
    assert (s.positions[:, 1] == (2.0, 1.5)).all()
    env.reset(seed=0, options={"evader_0": p})   # the pursuers are drawn, seeing the evader
    assert env.world_state().visible.all()
    bad = p.copy()
    bad[2] = (8.0, 8.0)                          # inside the pentagon
    with pytest.raises(ValueError, match=r"options\['pursuer_0'\] in world 2 .* overlaps"):
        env.reset(options={"pursuer_0": bad})
    with pytest.raises(ValueError, match=r"in world 3, pursuer_0 .* does not see the evader"):
        e = p.copy()
        e[3] = (8.0, 15.0)
        q = p.copy()
        q[3] = (8.0, 1.0)
        env.reset(options={"pursuer_0": q, "evader_0": e})
    nan = p.copy()
    nan[1, 0] = np.nan
    with pytest.raises(ValueError, match="in world 1 is not a finite"):
        env.reset(options={"evader": nan})
    with pytest.raises(ValueError, match=r"shape \(4, 2\)"):
        env.reset(options={"evader": np.zeros((3, 2))})


def test_bad_actions_name_the_agent_and_the_world():
    env = BatchTrackingEnv(5, map="corner")
    with pytest.raises(RuntimeError, match="reset"):
        env.step(still(env, 5))
    env.reset(seed=0)
    acts = still(env, 5)
    acts["evader_0"][3] = (np.nan, 0.0)
    with pytest.raises(ValueError, match="action for evader_0 in world 3 is not finite"):
        env.step(acts)
    with pytest.raises(ValueError, match=r"actions\['pursuer_0'\] must have shape \(5, 2\)"):
        env.step({"pursuer_0": np.zeros((4, 2)), "evader_0": np.zeros((5, 2))})
    with pytest.raises(ValueError, match="no action for evader_0"):
        env.step({"pursuer_0": np.zeros((5, 2))})
    with pytest.raises(ValueError, match="unknown agents"):
        env.step({**still(env, 5), "pursuer_9": np.zeros((5, 2))})
    with pytest.raises(ValueError, match="numbers"):
        env.step({"pursuer_0": "up", "evader_0": np.zeros((5, 2))})
    huge = still(env, 5)
    huge["pursuer_0"][:] = (1.5e308, -1.5e308)
    before = env.world_state().positions
    env.step(huge)                                # clipped, not refused
    v = env.world_state().velocities[:, 0]
    np.testing.assert_allclose(v, np.tile([np.sqrt(0.5), -np.sqrt(0.5)], (5, 1)), rtol=1e-12)
    assert np.isfinite(before).all()


def test_without_autoreset_finished_worlds_freeze_until_reset():
    env = BatchTrackingEnv(3, map="corner", max_cycles=4, autoreset=False)
    env.reset(seed=1)
    acts = still(env, 3)
    for _ in range(4):
        *_, trunc, infos = env.step(acts)
    assert trunc["evader_0"].all() and env.world_state().done.all()
    frozen = env.world_state().positions
    acts["evader_0"][:] = np.nan                  # finished worlds ignore (and do not check) actions
    obs, rew, term, trunc, _ = env.step(acts)
    np.testing.assert_array_equal(env.world_state().positions, frozen)
    assert trunc["evader_0"].all() and (rew["pursuer_0"] == 0).all() and not term["evader_0"].any()
    mask = np.array([True, False, True])
    env.reset(options={"reset_mask": mask})
    s = env.world_state()
    assert list(s.done) == [False, True, False] and list(s.step) == [0, 4, 0]
    assert list(s.episode) == [2, 1, 2]


def test_autoreset_reports_the_final_step():
    env = BatchTrackingEnv(2, map="corner", max_cycles=3)
    env.reset(seed=2)
    for _ in range(2):
        env.step(still(env, 2))
    before = env.world_state().positions
    obs, rew, term, trunc, infos = env.step(still(env, 2))
    info = infos["pursuer_0"]
    assert trunc["pursuer_0"].all() and info["_final"].all() and (info["winner"] == 1).all()
    np.testing.assert_array_equal(info["final_positions"], before)       # still: nothing moved
    s = env.world_state()
    assert (s.step == 0).all() and (s.episode == 2).all()
    assert not np.array_equal(s.positions, before)                        # new starts
    assert obs["pursuer_0"][:, 4].tolist() == [0.0, 0.0]                  # elapsed fraction restarts


def test_world_state_is_a_snapshot_with_scalar_views():
    env = BatchTrackingEnv(3, map="pillars", n_pursuers=2, v_p=1.5)
    env.reset(seed=0)
    s = env.world_state()
    assert isinstance(s, BatchWorldState) and s.num_envs == 3
    assert s.agents == ("pursuer_0", "pursuer_1", "evader_0") and list(s.pursuers) == [0, 1]
    assert list(s.evaders) == [2] and s.visible.shape == (3, 2, 1)
    scalar = TrackingEnv(map="pillars", n_pursuers=2, v_p=1.5)
    scalar.reset(seed=1)
    w, ref = s.world(1), scalar.world_state()
    assert w.max_speeds == ref.max_speeds and w.visible == ref.visible and w.time == ref.time
    for a in s.agents:
        np.testing.assert_array_equal(w.positions[a], ref.positions[a])
    s.positions[:] = 99.0
    assert env.world_state().positions[0, 0, 0] != 99.0
    with pytest.raises(IndexError):
        s.world(3)


def test_rewards_sparse_callable_and_batched():
    def scalar_fn(state, terminated, truncated):
        return {"evader_0": float(state.positions["evader_0"][0])}

    def batched_fn(state, terminated, truncated):
        return {"evader_0": state.positions[:, 1, 0]}

    batched_fn.batched = True
    outs = []
    for reward in ("sparse", scalar_fn, batched_fn):
        env = BatchTrackingEnv(3, map="pillars", reward=reward, max_cycles=2)
        env.reset(seed=4)
        env.step(still(env, 3))
        outs.append(env.step(still(env, 3))[1])
    assert (outs[0]["pursuer_0"] == 1.0).all() and (outs[0]["evader_0"] == -1.0).all()
    np.testing.assert_array_equal(outs[1]["evader_0"], outs[2]["evader_0"])
    assert (outs[1]["pursuer_0"] == 0).all()


def test_pickled_env_continues_identically():
    env = BatchTrackingEnv(4, map="office", max_cycles=30)
    env.reset(seed=3)
    rng = np.random.default_rng(0)
    acts = [{a: rng.uniform(-1, 1, (4, 2)) for a in env.possible_agents} for _ in range(80)]
    for act in acts[:20]:
        env.step(act)
    clone = pickle.loads(pickle.dumps(env))
    for act in acts[20:]:
        a, b = env.step(act), clone.step(act)
        for x, y in zip(a[:4], b[:4], strict=True):
            for k in x:
                np.testing.assert_array_equal(x[k], y[k])


def test_bad_construction():
    with pytest.raises(ValueError, match="num_envs"):
        BatchTrackingEnv(0)
    with pytest.raises(TypeError, match="did you mean 'v_p'"):
        BatchTrackingEnv(2, v_pp=1.0)
    env = BatchTrackingEnv(2)
    with pytest.raises(ValueError, match="seed must be"):
        env.reset(seed=[1, 2, 3])
    with pytest.raises(RuntimeError, match="reset"):
        env.world_state()
    assert env.observation_space("evader_0") == TrackingEnv().observation_space("evader_0")


@pytest.mark.parametrize("map_name", ["pillars", "office", "corner"])
def test_numpy_observation_form_equals_the_kernel(map_name):
    """The array-shaped numpy form (what a torch/JAX port follows) gives the kernel's bits."""
    env = BatchTrackingEnv(32, map=map_name, n_pursuers=2, n_corners=6)
    env.reset(seed=0)
    rng = np.random.default_rng(1)
    for _ in range(20):
        env.step({a: rng.uniform(-1, 1, (32, 2)) for a in env.possible_agents})
        s = env.world_state()
        args = (s.positions, s.velocities, s.los, s.step / env.max_cycles)
        np.testing.assert_array_equal(env._observer.observe(*args), env._observer.observe_numpy(*args))


def test_importing_the_envs_does_not_load_numba():
    import subprocess
    import sys

    code = ("import sys, vistrack.envs as e; assert 'numba' not in sys.modules; "
            "e.BatchTrackingEnv; assert 'numba' in sys.modules")
    subprocess.run([sys.executable, "-c", code], check=True)
