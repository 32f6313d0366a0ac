"""`make_vec_env` (the batched SB3 VecEnv) against the scalar single-agent views, world by world,
and with SB3's own machinery (VecMonitor, VecNormalize, PPO)."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from stable_baselines3 import PPO  # noqa: E402
from stable_baselines3.common.vec_env import VecMonitor, VecNormalize  # noqa: E402

from vistrack.baselines import make_vec_env  # noqa: E402
from vistrack.baselines.sb3.train import EnvFactory  # noqa: E402
from vistrack.envs.tracking import TrackingEnv  # noqa: E402
from vistrack.policies import make  # noqa: E402

CASES = {
    # evader vs greedy on pillars: action repeat, gain and the evader's shaping (terminal "zero")
    "evader-greedy": dict(role="evader", against=("greedy",), env={"map": "pillars", "max_cycles": 90},
                          action_repeat=4, action_gain=1.5, shaping=1.0, shaping_distance=0.0,
                          shaping_terminal="zero", horizon=0, starts="env"),
    # pursuer vs a pool with stateful (seeded) members, finite-T* starts, a horizon that is not a
    # multiple of the repeat, the pursuer's shaping (terminal "keep")
    "pursuer-pool": dict(role="pursuer", against=("to-corner", "random", "waypoints"),
                         env={"map": "corner", "max_cycles": 120}, action_repeat=3, action_gain=1.0,
                         shaping=-1.0, shaping_distance=1.0, shaping_terminal="keep", horizon=37,
                         starts="finite"),
    # evader vs a pool of analytic pursuers on the concave map; no shaping, short games, a fast evader
    "evader-analytic": dict(role="evader", against=("corner", "keep-distance", "field-time"),
                            env={"map": "office", "max_cycles": 40, "v_e": 1.6},
                          action_repeat=1, action_gain=1.0, shaping=0.0, shaping_distance=0.0,
                          shaping_terminal="zero", horizon=0, starts="env"),
}


def _batch(case: dict, num_envs: int):
    return make_vec_env(case["role"], case["against"], num_envs, action_repeat=case["action_repeat"],
                        action_gain=case["action_gain"], horizon=case["horizon"], starts=case["starts"],
                        shaping=case["shaping"], shaping_distance=case["shaping_distance"], gamma=0.99,
                        shaping_terminal=case["shaping_terminal"], **case["env"])


def _scalar(case: dict, opponent: str):
    """The scalar view of one world, wrapped exactly as `vistrack train`'s DummyVecEnv path wraps it."""
    return EnvFactory(case["role"], (opponent,), case["env"], case["action_repeat"], case["starts"],
                      case["horizon"], case["shaping"], 0.99, case["action_gain"], case["shaping_distance"],
                      case["shaping_terminal"])()


def _start_scalar(venv, case: dict, i: int):
    """A scalar view started where world i's current episode started, against the same opponent
    (the same name and the same policy seed)."""
    state = venv.world_state()
    opp_agent = "evader_0" if case["role"] == "pursuer" else "pursuer_0"
    pool = venv.pools[opp_agent]
    env = _scalar(case, pool.drawn(i))
    start = {a: tuple(state.positions[i, k]) for k, a in enumerate(state.agents)}
    obs, _ = env.reset(seed=0, options=start)
    env.unwrapped._active[opp_agent].reset(seed=int(pool.seeds[i]))  # the batch's draw
    return env, obs


@pytest.mark.parametrize("name", list(CASES))
def test_each_world_is_the_scalar_view(name):
    """Obs, rewards (shaped), dones, TimeLimit.truncated, terminal obs and the Monitor's episode
    record of every world equal those of the scalar view from the same start and opponent."""
    case = CASES[name]
    b, decisions = 8, 100
    venv = _batch(case, b)
    venv.seed(11)
    obs = venv.reset()
    scalars = [_start_scalar(venv, case, i) for i in range(b)]
    for i, (_, o) in enumerate(scalars):
        np.testing.assert_array_equal(obs[i], o)
    rng = np.random.default_rng(0)
    ends = {"terminated": 0, "truncated": 0}
    escape = [make("to-corner" if case["role"] == "evader" else "greedy", f"{case['role']}_0") for _ in range(b)]
    for _ in range(decisions):
        state = venv.world_state()  # the learner plays a scripted policy with noise: both ends happen
        act = np.stack([escape[i].act(obs[i], state.world(i)) for i in range(b)])
        act = (act + rng.normal(0.0, 0.3, size=(b, 2))).astype(np.float32)
        obs, rew, done, infos = venv.step(act)
        for i in range(b):
            env = scalars[i][0]
            o, r, term, trunc, info = env.step(act[i])
            assert done[i] == (term or trunc), (name, i)
            np.testing.assert_allclose(rew[i], np.float32(r), rtol=1e-6, atol=1e-6)
            if done[i]:
                assert infos[i]["TimeLimit.truncated"] == (trunc and not term)
                np.testing.assert_array_equal(infos[i]["terminal_observation"], o)
                assert infos[i]["episode"]["l"] == info["episode"]["l"]
                assert infos[i]["episode"]["r"] == pytest.approx(info["episode"]["r"], abs=1e-9)
                ends["terminated" if term else "truncated"] += 1
                scalars[i] = _start_scalar(venv, case, i)
                np.testing.assert_array_equal(obs[i], scalars[i][1])
            else:
                np.testing.assert_array_equal(obs[i], o)
                assert infos[i] == {}
    assert ends["terminated"] and ends["truncated"], ends  # both kinds of episode end were compared


def test_seeded_starts_are_the_scalar_envs():
    """seed(s): world i starts where TrackingEnv.reset(seed=s + i) starts; same seed, same run."""
    venv = make_vec_env("evader", "greedy", 4, map="office")
    venv.seed(5)
    venv.reset()
    state = venv.world_state()
    for i in range(4):
        env = TrackingEnv(map="office")
        env.reset(seed=5 + i)
        ws = env.world_state()
        for k, a in enumerate(state.agents):
            np.testing.assert_array_equal(state.positions[i, k], ws.positions[a])
    runs = []
    for _ in range(2):
        v = make_vec_env("pursuer", ["random", "to-corner"], 3, map="pillars", action_repeat=2)
        v.seed(3)
        out = [v.reset()]
        for t in range(60):
            out.append(v.step(np.full((3, 2), 0.1 * (t % 7 - 3), dtype=np.float32))[0])
        runs.append(np.stack(out))
    np.testing.assert_array_equal(runs[0], runs[1])


def test_pool_draws_every_member():
    venv = make_vec_env("pursuer", ["random", "to-corner", "waypoints"], 24, map="corner")
    venv.seed(0)
    venv.reset()
    assert {venv.pools["evader_0"].drawn(i) for i in range(24)} == {"random", "to-corner", "waypoints"}
    assert set(venv.reset_infos[0]["opponent"]) == {"evader_0"}


def test_time_limit_and_termination_flags():
    """max_cycles ends: TimeLimit.truncated (SB3 bootstraps); LOS broken: not."""
    venv = make_vec_env("evader", "random", 8, map="pillars", max_cycles=12)
    venv.seed(0)
    venv.reset()
    seen = {True: 0, False: 0}
    for _ in range(40):
        _, _, done, infos = venv.step(np.ones((8, 2), dtype=np.float32))
        for i in np.flatnonzero(done):
            info = infos[i]
            assert info["winner"] in (1, 2)
            assert info["TimeLimit.truncated"] == (info["winner"] == 1)
            assert info["terminal_observation"].shape == venv.observation_space.shape
            seen[info["TimeLimit.truncated"]] += 1
    assert seen[True] and seen[False]


def test_sb3_wrappers_and_ppo_learn():
    """VecMonitor, VecNormalize and a few hundred PPO steps run on it as on any SB3 VecEnv."""
    import torch

    torch.set_num_threads(1)
    venv = VecNormalize(VecMonitor(make_vec_env("evader", ["greedy", "random"], 16, map="pillars", monitor=False,
                                                max_cycles=30)))
    model = PPO("MlpPolicy", venv, n_steps=32, batch_size=128, n_epochs=1, seed=0, device="cpu")
    model.learn(total_timesteps=16 * 32 * 2)
    assert model.num_timesteps == 16 * 32 * 2
    assert len(model.ep_info_buffer) > 0 and all(set(e) >= {"r", "l", "t"} for e in model.ep_info_buffer)
    obs = venv.reset()
    assert obs.shape == (16, 34) and np.isfinite(obs).all()


@pytest.mark.parametrize("kwargs, match", [
    (dict(role="seeker", against="greedy"), "role"),
    (dict(role="evader", against=[]), "against"),
    (dict(role="evader", against="nobody"), "unknown pursuer policy 'nobody'"),
    (dict(role="evader", against="greedy", action_repeat=0), "action_repeat"),
    (dict(role="evader", against="greedy", starts="finite"), "corner-game map"),
    (dict(role="evader", against="greedy", v_ee=0.8), "v_ee"),
])
def test_bad_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        make_vec_env(num_envs=2, map="pillars", **kwargs)


def test_bad_actions():
    venv = make_vec_env("evader", "greedy", 2, map="pillars")
    venv.reset()
    with pytest.raises(ValueError, match=r"shape \(2, 2\)"):
        venv.step(np.zeros((3, 2)))
    with pytest.raises(ValueError, match="not finite"):
        venv.step(np.array([[0.0, np.nan], [0.0, 0.0]]))
