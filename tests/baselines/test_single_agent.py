"""Single-agent views: Gymnasium's and SB3's env checkers, ids, opponents and opponent pools."""

from __future__ import annotations

import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env, data_equivalence

import vistrack.envs  # noqa: F401  (registers the ids)
from vistrack.baselines.sb3.single_agent import EvaderEnv, PursuerEnv
from vistrack.envs.errors import InputError
from vistrack.envs.infos import WINNER_PURSUER


@pytest.mark.parametrize("make", [lambda: EvaderEnv(pursuer="greedy", map="pillars", n_rays=8),
                                  lambda: PursuerEnv(evader=["random"], map="office"),
                                  lambda: EvaderEnv(pursuer=["greedy", "random"], map="corner",
                                                    n_pursuers=2),
                                  lambda: PursuerEnv(evader=["to-corner", "random"], map="office",
                                                     n_pursuers=3, n_evaders=2)],
                         ids=["evader", "pursuer", "evader-2-pursuers", "pursuer-3x2"])
def test_gymnasium_and_sb3_checkers(make):
    check_env(make(), skip_render_check=True)
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb3_checker.check_env(make(), warn=True)


def test_registered_ids_make_the_views():
    ev = gymnasium.make("vistrack/Evader-v0", pursuer="greedy", map="corner")
    pu = gymnasium.make("vistrack/Pursuer-v0", evader="random", map="pillars", v_p=1.2)
    assert isinstance(ev.unwrapped, EvaderEnv) and isinstance(pu.unwrapped, PursuerEnv)
    assert pu.unwrapped.env.config.v_p == 1.2
    obs, info = ev.reset(seed=0)
    assert ev.observation_space.contains(obs) and info["opponent"] == {"pursuer_0": "greedy"}


def test_greedy_pursuer_is_the_opponent():
    env = EvaderEnv(pursuer="greedy", map="pillars")
    env.reset(seed=0, options={"pursuer": (1.0, 1.0), "evader": (4.0, 1.0)})
    env.step(np.zeros(2, dtype=np.float32))
    p = env.world_state().positions["pursuer_0"]
    np.testing.assert_allclose(p, [1.05, 1.0], atol=1e-9)   # moved straight at the evader, at v_p


def test_episode_rewards_and_end():
    env = EvaderEnv(pursuer="greedy", map="corner", max_cycles=5)
    env.reset(seed=1)
    total, done, steps = 0.0, False, 0
    while not done:
        _, r, term, trunc, info = env.step(np.zeros(2, dtype=np.float32))
        total += r
        done = term or trunc
        steps += 1
    assert steps == 5 and trunc and total == pytest.approx(-0.25) and info["winner"] == WINNER_PURSUER
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(2, dtype=np.float32))


def test_opponent_pool_is_drawn_from_the_reset_seed():
    pool = ["greedy", "random"]
    a, b = PursuerEnv(evader=["random"], map="corner"), EvaderEnv(pursuer=pool, map="corner")
    drawn = {EvaderEnv(pursuer=pool, map="corner").reset(seed=s)[1]["opponent"]["pursuer_0"]
             for s in range(12)}
    assert drawn == set(pool)
    for seed in (0, 1, 2):
        c = EvaderEnv(pursuer=pool, map="corner")
        out_b, out_c = b.reset(seed=seed), c.reset(seed=seed)
        assert data_equivalence(out_b, out_c, exact=True)
        for _ in range(20):
            act = np.array([0.3, -0.7], dtype=np.float32)
            step_b, step_c = b.step(act), c.step(act)
            assert data_equivalence(step_b, step_c, exact=True)
            if step_b[2] or step_b[3]:
                break
    assert a.reset(seed=0)[1]["opponent"] == {"evader_0": "random"}


def test_bad_opponents():
    with pytest.raises(ValueError, match="unknown pursuer policy 'nobody'"):
        EvaderEnv(pursuer="nobody")
    with pytest.raises(ValueError, match="pursuer must be a policy name"):
        EvaderEnv(pursuer=[])
    with pytest.raises(ValueError, match="unknown env argument"):
        PursuerEnv(evader="random", mapp="corner")


def test_pursuer_view_with_several_evaders_plays_until_all_escaped():
    env = PursuerEnv(evader="to-corner", map="office", n_pursuers=1, n_evaders=3, v_e=2.0, max_cycles=400)
    _, info = env.reset(seed=4)
    assert set(info["opponent"]) == {"evader_0", "evader_1", "evader_2"}
    total, done = 0.0, False
    while not done:
        _, r, term, trunc, info = env.step(np.zeros(2, dtype=np.float32))  # the learner stands still
        total += r
        done = term or trunc
    assert total == pytest.approx(float(info["tracked_times"].sum()))  # the team reward, per evader
    assert term == bool(info["escaped"].all())


def test_evader_view_with_teammates():
    """n_evaders = 2: evader_1 plays the teammates' policy; the learner's return is minus its own
    tracked time and its episode ends the step it escapes."""
    env = EvaderEnv(pursuer="greedy", map="pillars", n_pursuers=2, n_evaders=2, teammates="to-corner",
                    v_e=2.0, v_p=0.5, max_cycles=200)
    assert env.observation_space.shape == (5 + 5 * 3 + 16 + 8,)
    assert env.opponent == {} and env._pools["evader_1"] == ("to-corner",)
    ends = 0
    for seed in range(6):
        env.reset(seed=seed)
        total, done = 0.0, False
        while not done:
            _, r, term, trunc, info = env.step(np.array([1.0, 0.4], dtype=np.float32))
            total += r
            done = term or trunc
        assert total == pytest.approx(-float(info["tracked_times"][0]))
        assert term == bool(info["escaped"][0])
        ends += term
    assert ends >= 1   # the learner escaped at least once (its episode ended there)
    with pytest.raises(InputError, match="teammates"):
        EvaderEnv(pursuer="greedy", n_evaders=2, teammates=[])
