"""`make_vec_env("evader", ..., n_evaders=m, teammates=...)`: a learned evader trained against a
team, with its teammates as fixed policies, on the batch; every world is the scalar `EvaderEnv`
with the same teammates from the same start (observations, rewards, episode ends)."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from vistrack.baselines import make_vec_env  # noqa: E402
from vistrack.baselines.sb3.single_agent import EvaderEnv  # noqa: E402

KWARGS = dict(map="pillars", n_pursuers=2, n_evaders=2, v_p=0.6, v_e=1.5, max_cycles=80)


def test_team_evader_worlds_are_the_scalar_views():
    b = 6
    venv = make_vec_env("evader", "greedy", b, teammates="to-corner", **KWARGS)
    assert venv.pools["evader_1"].names == ("to-corner",) and venv.pools["pursuer_1"].names == ("greedy",)
    venv.seed(3)
    obs = venv.reset()
    assert obs.shape == (b, 5 + 5 * 3 + 16 + 8)

    def scalar(i):
        state = venv.world_state()
        env = EvaderEnv(pursuer="greedy", teammates="to-corner", **KWARGS)
        o, _ = env.reset(seed=0, options={a: tuple(state.positions[i, k]) for k, a in enumerate(state.agents)})
        return env, o

    envs = [scalar(i) for i in range(b)]
    for i in range(b):
        np.testing.assert_array_equal(obs[i], envs[i][1])
    rng = np.random.default_rng(1)
    ends = 0
    for _ in range(120):
        act = rng.uniform(-1, 1, (b, 2)).astype(np.float32)
        obs, rew, done, infos = venv.step(act)
        for i in range(b):
            env = envs[i][0]
            o, r, term, trunc, _ = env.step(act[i])
            assert done[i] == (term or trunc)
            np.testing.assert_allclose(rew[i], np.float32(r), atol=1e-6)
            if done[i]:
                np.testing.assert_array_equal(infos[i]["terminal_observation"], o)
                ends += 1
                envs[i] = scalar(i)
            else:
                np.testing.assert_array_equal(obs[i], o)
    assert ends >= 3


def test_evaluate_plays_every_pursuer_of_a_team():
    """The training evaluation against a team: every pursuer plays the opponent (the same
    episodes as `play` with the full line-up)."""
    from vistrack.baselines.evaluation.scoring import evaluate
    from vistrack.policies import make, play

    kwargs = {"map": "pillars", "n_pursuers": 2, "max_cycles": 60}
    got = evaluate(make("to-corner", "evader_0"), ["team-field-time"], kwargs, [0, 1, 2])
    ref = list(play({"pursuer_0": "team-field-time", "pursuer_1": "team-field-time", "evader_0": "to-corner"},
                    [0, 1, 2], env_kwargs=kwargs))
    assert got["opponents"]["team-field-time"]["tracking_time"] == pytest.approx(
        np.mean([r.tracking_time for r in ref]))
