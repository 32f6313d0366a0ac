"""Warm start by behaviour cloning: the returns it fits, the clone it makes, the run it records."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from vistrack.baselines.sb3.train import TrainConfig, train  # noqa: E402
from vistrack.baselines.sb3.warm_start import _discounted  # noqa: E402
from vistrack.envs.errors import InputError  # noqa: E402


def test_discounted_returns_match_a_per_episode_loop():
    rng = np.random.default_rng(0)
    t_len, b, gamma = 40, 5, 0.9
    rewards = rng.normal(size=(t_len, b))
    done = rng.random((t_len, b)) < 0.15
    got, valid = _discounted(rewards, done, gamma)
    for w in range(b):  # the reference: walk each world forward, episode by episode
        start = 0
        for t in range(t_len):
            if done[t, w] or t == t_len - 1:
                ep = rewards[start:t + 1, w]
                for k in range(len(ep)):
                    ref = sum(gamma ** j * ep[k + j] for j in range(len(ep) - k))
                    assert valid[start + k, w] == bool(done[t, w])
                    if done[t, w]:
                        assert got[start + k, w] == pytest.approx(ref, abs=1e-12)
                start = t + 1


def _cfg(**kw: object) -> TrainConfig:
    base = dict(role="evader", against=("greedy",), map="pillars", steps=512, n_envs=16, eval_every=512,
                eval_episodes=6, final_eval_episodes=2, checkpoint_every=0, env={"max_cycles": 200},
                hyper={"n_steps": 32, "batch_size": 128, "policy_kwargs": {"net_arch": [128, 128]}},
                warm_start="to-corner", warm_start_decisions=8192, warm_start_epochs=15)
    base.update(kw)
    return TrainConfig(**base)  # type: ignore[arg-type]


def test_warm_start_clones_the_teacher_and_the_run_records_it(tmp_path):
    from vistrack.baselines.sb3.adapters import load_policy
    from vistrack.envs.tracking import TrackingEnv
    from vistrack.policies.registry import make

    res = train(_cfg(), tmp_path / "run", progress=False)
    warm = res.sidecar["warm_start"]
    assert warm["teacher"] == "to-corner" and warm["decisions"] == 8192 and warm["episodes"] > 0
    rows = [json.loads(x) for x in (tmp_path / "run" / "eval.jsonl").read_text().splitlines()]
    assert rows[0]["step"] == 0 and rows[0]["train_seconds"] == pytest.approx(warm["seconds"], abs=0.01)
    # the clone heads where the teacher heads: on fresh states of other seeds (scalar env, scalar policies)
    clone, teacher = load_policy(res.model_path, "evader_0"), make("to-corner", "evader_0")
    env = TrackingEnv(map="pillars", max_cycles=200)
    cos = []
    for seed in range(30):
        obs, _ = env.reset(seed=500 + seed)
        clone.reset(seed)
        a, b = clone.act(obs["evader_0"], env.world_state()), teacher.act(obs["evader_0"], env.world_state())
        na, nb = np.linalg.norm(a), np.linalg.norm(b)
        cos.append(float(a @ b / (na * nb)) if na > 1e-6 and nb > 1e-6 else 1.0)
    assert np.median(cos) > 0.8, cos


def test_warm_start_errors_name_the_culprit(tmp_path):
    with pytest.raises(InputError, match="--warm-start needs the batched VecEnv"):
        train(_cfg(vec="dummy"), tmp_path / "a", progress=False)
    with pytest.raises(InputError, match="--warm-start: unknown evader policy .greedy."):
        train(_cfg(warm_start="greedy"), tmp_path / "b", progress=False)  # a pursuer, not an evader


def test_dagger_plays_the_actor_and_labels_with_the_teacher():
    from vistrack.baselines.sb3.batch_vec_env import BatchVecEnv
    from vistrack.baselines.sb3.warm_start import collect

    venv = BatchVecEnv("evader", ("greedy",), 8, action_repeat=4, map="pillars", max_cycles=200)
    try:
        still = collect(venv, "to-corner", 256, 0.99, 5, actor=lambda obs: np.zeros((len(obs), 2), np.float32))
        moving = collect(venv, "to-corner", 256, 0.99, 5)
    finally:
        venv.close()
    # the evader that played stood still (its own velocity, obs[2:4], is 0 after its first decision),
    # while the labels are the teacher's moves; the teacher's own play moves it
    assert np.abs(still["obs"][8:, 2:4]).max() == 0.0
    assert np.linalg.norm(still["actions"], axis=1).min() > 0.5
    assert np.abs(moving["obs"][8:, 2:4]).max() > 0.5
    assert still["obs"].shape == moving["obs"].shape == (256, moving["obs"].shape[1])
    assert np.array_equal(still["obs"][:8], moving["obs"][:8])  # the same seeded worlds at the start


def test_dagger_rounds_are_recorded(tmp_path):
    res = train(_cfg(warm_start_decisions=1024, warm_start_epochs=3, warm_start_dagger=2, steps=64, eval_every=0),
                tmp_path / "run", progress=False)
    warm = res.sidecar["warm_start"]
    assert warm["dagger_rounds"] == 2 and len(warm["clone_win_rates"]) == 2
    assert warm["decisions"] == 3 * 1024  # the teacher's collection and two rounds of the clone's states
