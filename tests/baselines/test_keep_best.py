"""Keep-best selection (`TrainConfig.keep_best`): the model a run keeps is the best one its evaluations saw."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from vistrack.baselines.sb3.callbacks import KeepBest  # noqa: E402
from vistrack.baselines.sb3.train import TrainConfig, train  # noqa: E402


class _Model:
    """Stands in for an SB3 model: `save` writes its current tag, `set_parameters` reads one back."""

    def __init__(self) -> None:
        self.tag, self.loaded = "", None

    def save(self, path: str) -> None:
        with open(path, "w") as fh:
            fh.write(self.tag)

    def set_parameters(self, path: str, **_: object) -> None:
        with open(path) as fh:
            self.loaded = fh.read()


def _result(step: int, rate: float, time: float) -> dict:
    return {"step": step, "win_rate": rate, "tracking_time": time,
            "opponents": {"x": {"episodes": 10}}}


@pytest.mark.parametrize("role, winner", [("evader", "c"), ("pursuer", "b")])
def test_keep_best_takes_the_highest_rate_then_the_role_s_better_time(tmp_path, role, winner):
    model, keep = _Model(), KeepBest(tmp_path, role)
    # b and c tie on the rate: an evader wants the shorter tracking time (c), a pursuer the longer (b)
    for tag, step, rate, t in (("a", 0, 0.5, 9.0), ("b", 10, 0.7, 8.0), ("c", 20, 0.7, 6.0), ("d", 30, 0.6, 1.0),
                               ("e", 40, 0.7, 6.0)):  # e equals c: the earlier model stays
        model.tag = tag
        keep.offer(model, _result(step, rate, t))
    assert keep.restore(model)["step"] == {"b": 10, "c": 20}[winner]
    assert model.loaded == winner
    again = KeepBest(tmp_path, role)  # a resumed run reads the best of its first part
    assert again.best == keep.best and again.best["episodes"] == 10
    model.tag = "f"
    assert not again.offer(model, _result(50, 0.6, 1.0)) and again.offer(model, _result(60, 0.9, 9.0))


def test_keep_best_needs_evaluations():
    with pytest.raises(ValueError, match="keep_best.*eval_every=0"):  # pydantic wraps the InputError
        TrainConfig(role="evader", against=("greedy",), map="pillars", keep_best=True, eval_every=0)


def test_a_run_keeps_the_weights_of_its_best_evaluation(tmp_path):
    from stable_baselines3 import PPO

    from vistrack.baselines.sb3.adapters import load_model

    cfg = TrainConfig(role="evader", against=("greedy",), map="pillars", steps=2048, n_envs=16, eval_every=512,
                      eval_episodes=8, final_eval_episodes=2, checkpoint_every=0, env={"max_cycles": 200},
                      hyper={"n_steps": 32, "batch_size": 128, "learning_rate": 3e-3}, warm_start="to-corner",
                      warm_start_decisions=2048, warm_start_epochs=5, keep_best=True)
    res = train(cfg, tmp_path / "run", progress=False)
    rows = [json.loads(x) for x in (tmp_path / "run" / "eval.jsonl").read_text().splitlines()]
    assert rows[0]["step"] == 0 and rows[-1]["step"] == res.steps  # the clone and the last model are candidates
    # the reference: the first row of the highest rate, ties to the shortest tracking time
    best = min(rows, key=lambda r: (-r["win_rate"], r["tracking_time"], r["step"]))
    assert res.sidecar["selected"]["step"] == best["step"]
    assert res.sidecar["selected"]["win_rate"] == best["win_rate"]
    assert [r["step"] for r in rows if r["best"]][-1] == best["step"]
    saved, _ = load_model(res.model_path)
    kept = PPO.load(str(tmp_path / "run" / KeepBest.MODEL), device="cpu")
    a, b = saved.policy.state_dict(), kept.policy.state_dict()
    assert a.keys() == b.keys() and all(np.array_equal(a[k].numpy(), b[k].numpy()) for k in a)
    assert res.steps == 2048  # the steps trained, not the step kept
