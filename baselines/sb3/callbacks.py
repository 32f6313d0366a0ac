"""SB3 callbacks of `vistrack train`: progress bar, checkpoints, evaluation through `play()`.

All three count environment steps (`model.num_timesteps`, summed over the vectorised
envs), so a resumed run keeps saving and evaluating on the same step grid. Importing this
module imports stable-baselines3; `vistrack.baselines.sb3.train` imports it lazily.
"""

from __future__ import annotations

import json
import os
import re
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from stable_baselines3.common.callbacks import BaseCallback
from tqdm import tqdm

from vistrack.baselines.evaluation.scoring import evaluate

CHECKPOINT_RE = re.compile(r"^ckpt_(\d+)_steps\.zip$")


def checkpoint_path(directory: Path, steps: int) -> Path:
    return directory / f"ckpt_{steps}_steps.zip"


def latest_checkpoint(directory: Path) -> tuple[Path, int] | None:
    """The checkpoint with the most steps in `directory`, or None."""
    found = [(p, int(m.group(1))) for p in directory.glob("ckpt_*_steps.zip")
             if (m := CHECKPOINT_RE.match(p.name))]
    return max(found, key=lambda pair: pair[1]) if found else None


def replay_buffer_path(checkpoint: Path) -> Path:
    return checkpoint.with_name(checkpoint.stem + "_replay.pkl")


def _crossed(model_steps: int, last: int, every: int) -> bool:
    return every > 0 and model_steps // every > last // every


class ProgressBar(BaseCallback):
    """A tqdm bar over the run's total steps, starting at the resumed step count."""

    def __init__(self, total: int, enabled: bool = True) -> None:
        super().__init__()
        self.total, self.enabled = total, enabled
        self.bar: tqdm | None = None

    def _on_training_start(self) -> None:
        self.bar = tqdm(total=self.total, initial=self.model.num_timesteps, unit="step", dynamic_ncols=True,
                        disable=not self.enabled, file=sys.stderr, desc="train")

    def _on_step(self) -> bool:
        assert self.bar is not None
        self.bar.update(self.model.num_timesteps - self.bar.n)
        return True

    def set_postfix(self, **kw: Any) -> None:
        if self.bar is not None:
            self.bar.set_postfix(**kw, refresh=False)

    def _on_training_end(self) -> None:
        if self.bar is not None:
            self.bar.close()


class Checkpoint(BaseCallback):
    """Saves ``ckpt_<steps>_steps.zip`` every `every` steps (plus the replay buffer for SAC)."""

    def __init__(self, directory: Path, every: int, keep: int = 2) -> None:
        super().__init__()
        self.directory, self.every, self.keep = directory, every, keep
        self._last = 0

    def _on_training_start(self) -> None:
        self._last = self.model.num_timesteps
        self.directory.mkdir(parents=True, exist_ok=True)

    def _on_step(self) -> bool:
        if _crossed(self.model.num_timesteps, self._last, self.every):
            self.save()
        self._last = self.model.num_timesteps
        return True

    def save(self) -> Path:
        """Save now (also called at the end of a run); prunes all but the newest `keep`."""
        path = checkpoint_path(self.directory, self.model.num_timesteps)
        tmp = path.with_name("tmp_" + path.name)
        self.model.save(str(tmp))  # then rename: an interrupted save never looks like a checkpoint
        model: Any = self.model  # off-policy algorithms (SAC) have a replay buffer to keep
        if getattr(model, "replay_buffer", None) is not None:
            model.save_replay_buffer(str(replay_buffer_path(path)))
        tmp.replace(path)
        ckpts = sorted((int(m.group(1)), p) for p in self.directory.glob("ckpt_*_steps.zip")
                       if (m := CHECKPOINT_RE.match(p.name)))
        for _, old in ckpts[:-self.keep]:
            old.unlink(missing_ok=True)
            replay_buffer_path(old).unlink(missing_ok=True)
        return path


class PlayEval(BaseCallback):
    """Every `every` steps: the current model (as `policy_fn(model)`) vs each opponent through `play()`.

    Logs ``eval/win_rate``, ``eval/tracking_time`` and per-opponent win rates to TensorBoard
    and appends one JSON line per evaluation to `log_path`, with ``step`` (learner decisions),
    ``seconds`` (the evaluation's own time) and ``train_seconds`` (wall time spent learning since
    this run (or resume) started, evaluations excluded: the x axis of a learning curve against
    wall time; `eval_seconds` is their running total) and ``load`` (the machine's 1-minute load
    average then: wall times are only comparable at similar loads). With `learned_batch` (default) the model
    plays all episodes as one batch when the opponents have vectorised forms (`evaluate`): the
    same starts and rules, ~10x faster, episodes equal to the scalar path's up to float32 roundoff
    of the batched forward pass (the final score of a run is played on the scalar path).
    """

    def __init__(self, policy_fn: Callable[[Any], Any], opponents: Sequence[str], env_kwargs: Mapping[str, Any],
                 seeds: Sequence[int], starts: Mapping[int, Any], every: int, log_path: Path, *,
                 on_result: Callable[[dict[str, Any]], None] | None = None, learned_batch: bool = True,
                 keep_best: KeepBest | None = None) -> None:
        super().__init__()
        self.keep_best = keep_best
        self.learned_batch = learned_batch
        self.policy_fn, self.opponents, self.env_kwargs = policy_fn, list(opponents), dict(env_kwargs)
        self.seeds, self.starts, self.every, self.log_path = list(seeds), starts, every, log_path
        self.on_result = on_result
        self._last = 0
        self._t0 = time.perf_counter()
        self.eval_seconds = 0.0
        self.last_step: int | None = None
        self.offset = 0.0  # learning seconds spent before this run's learn() (a warm start)

    def start_clock(self, offset: float = 0.0) -> None:
        """Learning time starts now, with `offset` seconds already spent (e.g. on a warm start)."""
        self._t0, self.eval_seconds, self.offset = time.perf_counter(), 0.0, float(offset)

    def _on_training_start(self) -> None:
        self._last = self.model.num_timesteps
        if self.last_step is None:  # not yet evaluated before learning (a warm start's step 0)
            self._t0, self.eval_seconds = time.perf_counter(), 0.0

    def _on_step(self) -> bool:
        if _crossed(self.model.num_timesteps, self._last, self.every):
            self.run()
        self._last = self.model.num_timesteps
        return True

    def run(self) -> dict[str, Any]:
        """Evaluate now; returns the `evaluate` result with "step" and "seconds" added."""
        t0 = time.perf_counter()
        policy = self.policy_fn(self.model)
        result = evaluate(policy, self.opponents, self.env_kwargs, self.seeds, self.starts,
                          learned_batch=self.learned_batch)
        seconds = time.perf_counter() - t0
        result = {"step": int(self.model.num_timesteps), "seconds": seconds,
                  "train_seconds": round(t0 - self._t0 - self.eval_seconds + self.offset, 3),
                  "load": round(os.getloadavg()[0], 2), **result}
        self.eval_seconds += seconds
        self.last_step = int(self.model.num_timesteps)
        if getattr(self.model, "_logger", None) is not None:  # none before learn() (a warm start's step 0)
            self.logger.record("eval/win_rate", result["win_rate"])
            self.logger.record("eval/tracking_time", result["tracking_time"])
            for name, score in result["opponents"].items():
                self.logger.record(f"eval/win_rate/{name}", score["win_rate"])
            self.logger.dump(self.model.num_timesteps)
        if self.keep_best is not None:
            result["best"] = self.keep_best.offer(self.model, result)
        with self.log_path.open("a") as fh:
            fh.write(json.dumps(result) + "\n")
        if self.on_result is not None:
            self.on_result(result)
        return result


class KeepBest:
    """The best model seen by a run's evaluations (SB3 ``EvalCallback``'s ``best_model``, by escapes).

    `offer` is called with each periodic evaluation (`PlayEval`'s result, the warm start's step 0
    included); when its score beats every earlier one it saves the model to ``best_model.zip`` and
    its score to ``best.json`` in `directory` (so a resumed run keeps the best of its first
    part). The score is the learner's win rate, ties going to the better mean tracking time (lower
    for an evader, higher for a pursuer) and then to the earlier model; `restore` loads the best
    weights into the model at the end of the run. The evaluations that choose are the run's own
    periodic ones (seeds from 1,000,000: never the final evaluation's, `vistrack exploit`'s or the
    tournament's), so the held-out scores of the model kept are not biased by the choice.
    """

    MODEL, META = "best_model.zip", "best.json"

    def __init__(self, directory: Path, role: str) -> None:
        self.directory, self.sign = directory, -1.0 if role == "evader" else 1.0
        path = directory / self.META
        self.best: dict[str, Any] | None = json.loads(path.read_text()) if path.is_file() else None

    def key(self, result: Mapping[str, Any]) -> tuple[float, float]:
        return float(result["win_rate"]), self.sign * float(result["tracking_time"])

    def offer(self, model: Any, result: Mapping[str, Any]) -> bool:
        """Save `model` if `result` (an evaluation of it) is the best so far; True if it was."""
        if self.best is not None and self.key(result) <= self.key(self.best):
            return False
        self.directory.mkdir(parents=True, exist_ok=True)
        tmp = self.directory / ("tmp_" + self.MODEL)
        model.save(str(tmp))
        tmp.replace(self.directory / self.MODEL)
        self.best = {"step": int(result["step"]), "win_rate": float(result["win_rate"]),
                     "tracking_time": float(result["tracking_time"]),
                     "episodes": int(sum(s["episodes"] for s in result["opponents"].values()))}
        (self.directory / self.META).write_text(json.dumps(self.best, indent=2) + "\n")
        return True

    def restore(self, model: Any) -> dict[str, Any] | None:
        """Load the best weights into `model` (nothing if none was saved); returns their record."""
        path = self.directory / self.MODEL
        if self.best is None or not path.is_file():
            return None
        model.set_parameters(str(path), exact_match=True, device="cpu")
        return dict(self.best)


class Deadline(BaseCallback):
    """Stops learning at the first step after `seconds` of wall time since learning started.

    With `excluded` (a callable returning seconds, e.g. a `PlayEval`'s ``eval_seconds``), that
    time does not count: the budget is the learning's own, evaluations aside.
    """

    def __init__(self, seconds: float, excluded: Callable[[], float] | None = None) -> None:
        super().__init__()
        if not seconds > 0:
            raise ValueError(f"the time budget must be > 0 s, got {seconds!r}")
        self.seconds = float(seconds)
        self.excluded = excluded
        self._t0 = 0.0

    def _on_training_start(self) -> None:
        self._t0 = time.perf_counter()

    def _on_step(self) -> bool:
        spent = time.perf_counter() - self._t0 - (self.excluded() if self.excluded else 0.0)
        return spent < self.seconds


class TStarCurriculum(BaseCallback):
    """A curriculum over finite-T* starts (corner map, ``starts="finite"``, the batched VecEnv).

    Training starts only from starts whose guaranteed tracking time T* is at most a cap (s) that
    grows linearly with the learner's decisions, from `first` at step 0 to the VecEnv's
    `t_star_bound` (the largest finite T* of the map) at `steps`, after which every finite-T*
    start is drawn: short escapes (the evader near the corner, the sight line about to cross
    it) first, long runs later. The cap is a function of ``model.num_timesteps`` alone, so a
    resumed run continues where it was. `apply` sets it on the VecEnv (`BatchVecEnv.t_star_max`).
    """

    def __init__(self, venv: Any, first: float, steps: int) -> None:
        super().__init__()
        if not first > 0 or steps < 1:
            raise ValueError(f"curriculum: first cap must be > 0 s and steps >= 1, got {first!r}, {steps!r}")
        self.venv, self.first, self.steps = venv, float(first), int(steps)
        self.end = float(venv.t_star_bound)

    def cap(self, num_timesteps: int) -> float:
        """The T* cap (s) after `num_timesteps` decisions (inf once the curriculum is over)."""
        if num_timesteps >= self.steps:
            return float("inf")
        return self.first + (self.end - self.first) * num_timesteps / self.steps

    def apply(self, num_timesteps: int) -> float:
        self.venv.t_star_max = self.cap(num_timesteps)
        return self.venv.t_star_max

    def _on_step(self) -> bool:
        self.apply(self.model.num_timesteps)
        return True
