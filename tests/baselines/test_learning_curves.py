"""Learning curves: the periodic evaluations' log (train_seconds, load, step), its reader and
figure, the curve script end to end, batched training evaluations against the scalar path, and
the time budget that leaves evaluations out."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from vistrack.baselines.sb3.train import TrainConfig, train  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
ENV = {"max_cycles": 120, "n_rays": 8, "n_corners": 2}


def _config(**kw: object) -> TrainConfig:
    base = dict(role="evader", against=("greedy",), map="pillars", steps=1024, seed=1, env=ENV,
                hyper={"n_steps": 32, "batch_size": 64}, n_envs=8, eval_every=512, eval_episodes=6,
                final_eval_episodes=2, checkpoint_every=0)
    base.update(kw)
    return TrainConfig(**base)  # type: ignore[arg-type]


def test_eval_log_has_learning_time_and_load_and_the_curve_reads_it(tmp_path):
    from vistrack.baselines.figures.learning_curves import curves_figure, read_curve

    res = train(_config(), tmp_path / "run", progress=False)
    rows = [json.loads(x) for x in (tmp_path / "run" / "eval.jsonl").read_text().splitlines()]
    assert [r["step"] for r in rows] == [512, 1024]
    secs = [r["train_seconds"] for r in rows]
    assert 0 < secs[0] < secs[1] <= res.seconds  # learning time only: less than the run's wall time
    assert secs[1] < res.seconds - sum(r["seconds"] for r in rows) + 1.0
    assert all(r["load"] >= 0 for r in rows)
    curve = read_curve(tmp_path / "run", "x")
    np.testing.assert_array_equal(curve.env_steps, [512 * 4, 1024 * 4])  # decisions x action repeat
    np.testing.assert_array_equal(curve.rate, [r["win_rate"] for r in rows])
    assert np.all(curve.lo <= curve.rate) and np.all(curve.rate <= curve.hi)
    png = curves_figure([curve, curve], tmp_path / "c.png", "t", peers=[("script", 0.5)])
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_final_evaluation_closes_the_curve_when_the_budget_stops_early(tmp_path):
    train(_config(steps=10**6, eval_every=512), tmp_path / "run", progress=False, max_seconds=4.0)
    rows = [json.loads(x) for x in (tmp_path / "run" / "eval.jsonl").read_text().splitlines()]
    meta = json.loads((tmp_path / "run" / "ppo-evader-pillars.json").read_text())
    assert rows[-1]["step"] == meta["steps"] < 10**6  # the last point is the model the run keeps
    # the deadline counts learning only: the evaluations' seconds come on top
    assert rows[-1]["train_seconds"] < 4.0 + 2.0


def test_batched_training_evaluation_plays_the_same_episodes_as_the_scalar_path(tmp_path):
    from vistrack.baselines.evaluation.scoring import eval_seeds, evaluate
    from vistrack.baselines.sb3.adapters import load_policy
    from vistrack.policies.starts import sample_starts

    model = ROOT / "baselines" / "sb3" / "models" / "ppo-evader-greedy.zip"
    policy = load_policy(model, "evader_0")
    kw = {"map": "pillars", "max_cycles": 200}
    seeds = eval_seeds(24)
    starts = sample_starts(kw, seeds)
    fast = evaluate(policy, ["greedy"], kw, seeds, starts, learned_batch=True)["opponents"]["greedy"]
    slow = evaluate(policy, ["greedy"], kw, seeds, starts)["opponents"]["greedy"]
    # float32 roundoff of the batched forward pass may flip an episode now and then, not more
    assert abs(fast["wins"] - slow["wins"]) <= 2
    assert abs(fast["tracking_time"] - slow["tracking_time"]) < 1.0


def test_the_curve_script_trains_variants_in_their_own_processes_and_plots(tmp_path):
    out = tmp_path / "curves"
    cmd = [sys.executable, str(ROOT / "scripts" / "learning_curves.py"), "run", "--pursuer", "greedy",
           "--map", "pillars", "--minutes", "0.05", "--steps", "512", "--eval-every", "256", "--eval-episodes", "4",
           "--variant", "a", "obs_sightline=false", 'hyper={"n_steps": 32, "batch_size": 64}', "n_envs=8",
           f"env={json.dumps(ENV)}",
           "--variant", "b", 'hyper={"n_steps": 32, "batch_size": 64}', "n_envs=8", f"env={json.dumps(ENV)}",
           "obs_sightline=true",
           "--peer-evader", "to-corner", "--out", str(out), "--no-progress"]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert done.returncode == 0, done.stderr[-2000:]
    assert "| a |" in done.stdout and "| b |" in done.stdout and "peer to-corner" in done.stdout
    assert (out / "curves.png").is_file() and json.loads((out / "peers.json").read_text())
    assert json.loads((out / "a" / "a.json").read_text())["obs_sightline"] is False
    assert json.loads((out / "b" / "b.json").read_text())["obs_sightline"] is True
    bad = subprocess.run([*cmd[:4], "greedy", "--variant", "ok", "--variant", "c", "n_envz=3", "--out",
                          str(tmp_path / "x")], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert bad.returncode == 2 and "--variant c: 'n_envz'" in bad.stderr and "Traceback" not in bad.stderr
    assert not (tmp_path / "x").exists()  # refused before any variant trained
