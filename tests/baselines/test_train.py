"""End-to-end training pipeline: a short PPO run learns, saves, reloads, resumes.

One module-scoped run (a few thousand steps on a tiny one-obstacle room) is shared by the
tests here; each resume/reproducibility test trains its own few hundred steps.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from vistrack.baselines.evaluation.scoring import evaluate  # noqa: E402
from vistrack.baselines.sb3.adapters import SB3Policy, load_model, read_sidecar  # noqa: E402
from vistrack.baselines.sb3.train import TrainConfig, eval_starts, live_env_kwargs, train  # noqa: E402
from vistrack.policies.play import play  # noqa: E402
from vistrack.policies.registry import make  # noqa: E402

# An 8 m x 8 m room with one 2 m block in the middle: an evader escapes by putting the block
# between itself and the pursuer. Short episodes keep the run and its evaluations fast.
TINY_MAP = {"name": "tiny", "bounds": [0, 0, 8, 8], "obstacles": [[[3, 3], [5, 3], [5, 5], [3, 5]]]}
ENV = {"max_cycles": 150, "n_rays": 8, "n_corners": 2}
EVAL_EPISODES = 40


def tiny_config(tmp: Path, **kw: object) -> TrainConfig:
    path = tmp / "tiny.json"
    path.write_text(json.dumps(TINY_MAP))
    base = dict(role="evader", against=("random",), map=str(path), algo="ppo", steps=8192, seed=3,
                env=ENV, hyper={"n_steps": 32, "batch_size": 64, "learning_rate": 1e-3}, n_envs=8,
                vec="dummy", eval_every=4096, eval_episodes=10, final_eval_episodes=EVAL_EPISODES,
                checkpoint_every=4096, action_repeat=4, shaping=2.0)
    base.update(kw)
    return TrainConfig(**base)  # type: ignore[arg-type]


@pytest.fixture(scope="module")
def trained(tmp_path_factory: pytest.TempPathFactory) -> tuple[TrainConfig, Path]:
    tmp = tmp_path_factory.mktemp("train")
    config = tiny_config(tmp)
    result = train(config, tmp / "run", progress=False)
    return config, result.model_path


def test_training_beats_the_untrained_model_and_a_random_evader(trained, tmp_path):
    config, path = trained
    live = live_env_kwargs(read_sidecar(path)["env_kwargs"])
    seeds = list(range(2_000_000, 2_000_000 + EVAL_EPISODES))  # the sidecar's final evaluation seeds
    starts = eval_starts(config, live, seeds)
    after = read_sidecar(path)["eval"]["opponents"]["random"]
    # the same run with zero steps of learning: the model as initialised by the seed
    from vistrack.baselines.sb3.adapters import algo_class
    from vistrack.baselines.sb3.train import hyperparameters, training_vec_env

    venv = training_vec_env(config)
    try:
        fresh = algo_class("ppo")("MlpPolicy", venv, seed=config.seed, device="cpu", **hyperparameters(config))
    finally:
        venv.close()
    before = evaluate(SB3Policy(fresh, "evader_0", action_repeat=4), ["random"], live, seeds, starts)
    rand = evaluate(make("random", "evader_0"), ["random"], live, seeds, starts)
    before_rate = before["opponents"]["random"]["win_rate"]
    random_rate = rand["opponents"]["random"]["win_rate"]
    # learned something measurable: clearly above both baselines on identical starts (measured:
    # 0.65 after 8192 steps vs 0.05 untrained and 0.075 for the random evader)
    assert after["win_rate"] >= max(before_rate, random_rate) + 0.3, (after, before_rate, random_rate)
    assert after["win_rate_ci"][0] > max(before_rate, random_rate)
    assert after["tracking_time"] < min(before["tracking_time"], rand["tracking_time"]) - 1.0


def test_sidecar_records_the_run(trained):
    config, path = trained
    meta = read_sidecar(path)
    assert meta["steps"] == config.steps and meta["env_steps"] == 4 * config.steps
    assert meta["opponents"] == ["random"] and meta["seed"] == 3 and meta["role"] == "evader"
    assert meta["speeds"] == {"v_p": 1.0, "v_e": 0.8}
    assert meta["observation"]["shape"] == [5 + 5 + 8 + 4]
    assert meta["env_kwargs"]["map"]["name"] == "tiny"  # a map file is stored in full
    assert meta["versions"]["vistrack"]
    assert 0.0 <= meta["eval"]["win_rate"] <= 1.0


def test_saved_model_and_sidecar_hold_no_path_of_the_run(trained):
    """A model is a file to share (six are shipped): the run folder, here an absolute tmp path,
    must not travel in it (SB3 stores its tensorboard_log; a shipped model once carried one)."""
    import zipfile

    _, path = trained
    run = str(path.parent)
    with zipfile.ZipFile(path) as z:
        assert all(run not in z.read(name).decode("latin-1") for name in z.namelist())
    assert run not in path.with_suffix(".json").read_text()


def test_saved_model_reloads_with_identical_actions(trained):
    config, path = trained
    model, _ = load_model(path)
    in_memory = SB3Policy(model, "evader_0", action_repeat=4)
    by_path = make(str(path), "evader_0")  # the registry's loader entry point
    live = live_env_kwargs(read_sidecar(path)["env_kwargs"])
    a = next(play({"pursuer_0": "random", "evader_0": in_memory}, [7], env_kwargs=live, record=True))
    b = next(play({"pursuer_0": "random", "evader_0": by_path}, [7], env_kwargs=live, record=True))
    assert a.steps == b.steps and a.winner == b.winner
    np.testing.assert_array_equal(a.trajectory["evader_0"], b.trajectory["evader_0"])
    obs = np.random.default_rng(0).uniform(-1, 1, size=(50, 22)).astype(np.float32)
    for o in obs:
        in_memory.reset(), by_path.reset()
        np.testing.assert_array_equal(in_memory.act(o), by_path.act(o))


def test_action_repeat_holds_the_decision(trained):
    _, path = trained
    policy = make(str(path), "evader_0")
    obs = np.random.default_rng(1).uniform(-1, 1, size=(8, 22)).astype(np.float32)
    acts = np.array([policy.act(o) for o in obs])
    np.testing.assert_array_equal(acts[0], acts[3])   # decided at call 0, held for 4 calls
    np.testing.assert_array_equal(acts[4], acts[7])
    assert not np.array_equal(acts[0], acts[4])


def test_layout_mismatch_is_a_clear_error(trained, tmp_path):
    _, path = trained
    copy = tmp_path / "m.zip"
    shutil.copy(path, copy)
    meta = json.loads(path.with_suffix(".json").read_text())
    meta["observation"]["layout"][-1][1] += 2  # as if trained with one more corner
    meta["observation"]["shape"][0] += 2
    copy.with_suffix(".json").write_text(json.dumps(meta))
    with pytest.raises(ValueError, match="observation layout changed"):
        make(str(copy), "evader_0")
    live = live_env_kwargs(read_sidecar(path)["env_kwargs"])
    with pytest.raises(ValueError, match="trained for another observation layout"):
        next(play({"pursuer_0": "random", "evader_0": str(path)}, [0], env_kwargs={**live, "n_rays": 16}))


def test_role_and_sidecar_errors(trained, tmp_path):
    _, path = trained
    with pytest.raises(ValueError, match="evader role"):
        make(str(path), "pursuer_0")
    bare = tmp_path / "bare.zip"
    shutil.copy(path, bare)
    with pytest.raises(ValueError, match="no metadata sidecar"):
        make(str(bare), "evader_0")


def test_resume_continues_the_step_count(tmp_path):
    config = tiny_config(tmp_path, steps=768, checkpoint_every=256, final_eval_episodes=2, n_envs=2,
                         hyper={"n_steps": 64, "batch_size": 64})
    out = tmp_path / "run"
    train(config, out, progress=False)
    ckpts = sorted(p.name for p in (out / "checkpoints").glob("ckpt_*.zip"))
    assert ckpts == ["ckpt_512_steps.zip", "ckpt_768_steps.zip"]  # the newest two are kept
    # an interruption after step 512: the newest checkpoint and the final model never got written
    (out / "checkpoints" / "ckpt_768_steps.zip").unlink()
    (out / f"{config.model_name}.zip").unlink()
    longer = tiny_config(tmp_path, steps=1024, checkpoint_every=256, final_eval_episodes=2, n_envs=2,
                         hyper={"n_steps": 64, "batch_size": 64})
    result = train(longer, out, resume=True, progress=False)
    assert result.resumed_from == 512
    assert result.steps == 1024 and read_sidecar(result.model_path)["steps"] == 1024
    assert (out / "checkpoints" / "ckpt_1024_steps.zip").is_file()
    with pytest.raises(ValueError, match="already holds a training run"):
        train(longer, out, progress=False)
    with pytest.raises(ValueError, match="other settings"):
        train(tiny_config(tmp_path, steps=1024, seed=4), out, resume=True, progress=False)


def test_same_seed_same_model_with_every_vec_env(tmp_path):
    import torch

    kw = dict(steps=256, n_envs=4, final_eval_episodes=1, checkpoint_every=0,
              hyper={"n_steps": 64, "batch_size": 64, "n_epochs": 2})
    params = {}
    for vec in ("dummy", "subproc"):
        result = train(tiny_config(tmp_path, vec=vec, **kw), tmp_path / vec, progress=False)
        assert result.sidecar["vec"] == {"dummy": "DummyVecEnv", "subproc": "SubprocVecEnv"}[vec]
        params[vec] = load_model(result.model_path)[0].policy.state_dict()
    pa = params["dummy"]
    for vec in ("subproc",):
        assert all(torch.equal(pa[k], params[vec][k]) for k in pa), vec
    c = train(tiny_config(tmp_path, vec="dummy", **{**kw, "seed": 4}), tmp_path / "c", progress=False)
    pc = load_model(c.model_path)[0].policy.state_dict()
    assert not all(torch.equal(pa[k], pc[k]) for k in pa)


def test_sac_trains_checkpoints_and_resumes(tmp_path):
    kw = dict(algo="sac", n_envs=2, final_eval_episodes=2, checkpoint_every=200, action_repeat=1,
              hyper={"learning_starts": 100, "batch_size": 64, "buffer_size": 2_000})
    out = tmp_path / "sac"
    train(tiny_config(tmp_path, steps=200, **kw), out, progress=False)
    assert (out / "checkpoints" / "ckpt_200_steps_replay.pkl").is_file()
    result = train(tiny_config(tmp_path, steps=400, **kw), out, resume=True, progress=False)
    assert result.resumed_from == 200 and result.steps == 400
    policy = make(str(result.model_path), "evader_0")
    action = policy.act(np.zeros(22, dtype=np.float32))
    assert action.shape == (2,) and action.dtype == np.float32 and np.all(np.abs(action) <= 1)


def test_bad_configs_name_the_culprit(tmp_path):
    with pytest.raises(ValueError, match="role"):
        TrainConfig(role="camera", against=("random",))
    with pytest.raises(ValueError, match="algo"):
        TrainConfig(role="evader", against=("random",), algo="dqn")
    # finite starts need a corner-game map, decided from the map's geometry when training starts
    # (a map file may be one), before anything is written
    with pytest.raises(ValueError, match="--starts finite needs a corner-game map .* got map 'pillars'"):
        train(tiny_config(tmp_path, map="pillars", starts="finite"), tmp_path / "finite", progress=False)
    assert not (tmp_path / "finite").exists()
    with pytest.raises(ValueError, match="shaping_terminal"):
        TrainConfig(role="pursuer", against=("random",), shaping_terminal="refund")
    pursuer, evader = TrainConfig(role="pursuer", against=("random",)), TrainConfig(role="evader", against=("random",))
    assert (pursuer.obs_directions, pursuer.shaping_terminal) == (True, "keep")
    assert (evader.obs_directions, evader.shaping_terminal) == (False, "zero")
    with pytest.raises(ValueError, match="unknown pursuer policy 'nobody'"):
        train(tiny_config(tmp_path, against=("nobody",)), tmp_path / "x", progress=False)


def test_vistrack_train_command(tmp_path, capsys):
    from vistrack.baselines.cli import main

    path = tmp_path / "tiny.json"
    path.write_text(json.dumps(TINY_MAP))
    base = ["train", "--role", "pursuer", "--against", "random,waypoints", "--map", str(path), "--steps", "128",
            "--n-envs", "2", "--vec", "dummy", "--hyper", "n_steps=32", "batch_size=32",
            "--max-cycles", "60", "--env", "n_rays=8", "n_corners=2", "--eval-every", "64",
            "--eval-episodes", "2", "--final-eval-episodes", "2", "--no-progress"]
    assert main([*base, "--out", str(tmp_path / "run")]) == 0
    out = capsys.readouterr().out
    assert "ppo-pursuer-tiny.zip" in out and "vs random" in out and "vs waypoints" in out
    meta = read_sidecar(tmp_path / "run" / "ppo-pursuer-tiny.zip")
    assert meta["opponents"] == ["random", "waypoints"] and meta["env_kwargs"]["max_cycles"] == 60
    assert len((tmp_path / "run" / "eval.jsonl").read_text().splitlines()) == 2  # at steps 64 and 128
    assert list((tmp_path / "run" / "tb").iterdir())  # TensorBoard event files
    # bad input: one line naming the culprit, exit code 2
    assert main([*base, "--out", str(tmp_path / "run2"), "--env", "n_rayz=4"]) == 2
    assert "n_rayz" in capsys.readouterr().err
    assert main([*base, "--out", str(tmp_path / "run")]) == 2
    assert "--resume" in capsys.readouterr().err


def test_batch_vec_env_is_the_default_and_learns(tmp_path):
    """vec="batch" (the default): the run learns on make_vec_env as it does on DummyVecEnv."""
    assert (TrainConfig(role="evader", against=("random",)).vec, TrainConfig(role="evader", against=("random",)).n_envs) \
        == ("batch", 64)
    config = tiny_config(tmp_path, vec="batch", n_envs=16, eval_every=0, checkpoint_every=4096)
    result = train(config, tmp_path / "batch", progress=False)
    assert result.sidecar["vec"] == "BatchVecEnv" and result.sidecar["n_envs"] == 16
    after = result.sidecar["eval"]["opponents"]["random"]
    live = live_env_kwargs(result.sidecar["env_kwargs"])
    seeds = list(range(2_000_000, 2_000_000 + EVAL_EPISODES))
    rand = evaluate(make("random", "evader_0"), ["random"], live, seeds, eval_starts(config, live, seeds))
    # the DummyVecEnv run of the same config reaches 0.65; the random evader 0.075
    assert after["win_rate"] >= rand["opponents"]["random"]["win_rate"] + 0.3, after
    resumed = train(tiny_config(tmp_path, vec="batch", n_envs=16, eval_every=0, checkpoint_every=4096,
                                steps=8192 + 2048), tmp_path / "batch", resume=True, progress=False)
    assert resumed.resumed_from == 8192 and resumed.steps >= 8192 + 2048


def test_batch_falls_back_to_dummy_without_a_vectorised_opponent(tmp_path):
    from vistrack.policies import make_batch

    name = "max-min-escape"
    config = tiny_config(tmp_path, against=(name,), vec="batch", n_envs=2, steps=64, eval_every=0,
                         checkpoint_every=0, final_eval_episodes=1, hyper={"n_steps": 32, "batch_size": 64})
    result = train(config, tmp_path / "fallback", progress=False)
    vectorised = make_batch(name, "pursuer_0").vectorised
    assert result.sidecar["vec"] == ("BatchVecEnv" if vectorised else "DummyVecEnv")
