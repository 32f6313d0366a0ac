"""Learning curves of `vistrack train` runs: escape (win) rate on the run's fixed evaluation seeds
against env steps and against wall time spent learning.

A run folder's ``eval.jsonl`` (written by `vistrack.baselines.sb3.callbacks.PlayEval`) holds one
line per periodic evaluation: ``step`` (learner decisions), ``train_seconds`` (learning time,
evaluations excluded) and the per-opponent scores with their 95% Wilson intervals; ``run.json``
holds the config (its ``action_repeat`` turns decisions into env steps); a warm-started run's
``warm_start.json`` adds the env steps its teacher played before learning (the curve starts
there; its learning seconds include the warm start too). `read_curve` reads them,
`curves_figure` draws several runs side by side (a line per run, its interval as a band).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vistrack.envs.errors import InputError


@dataclass(frozen=True)
class Curve:
    """One run's evaluations: env steps, learning seconds, win rate and its interval per point."""

    label: str
    env_steps: np.ndarray
    seconds: np.ndarray
    rate: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    episodes: int

    def final(self) -> tuple[float, float, float]:
        """(rate, lo, hi) of the last evaluation."""
        return float(self.rate[-1]), float(self.lo[-1]), float(self.hi[-1])


def read_curve(run_dir: str | Path, label: str | None = None) -> Curve:
    """The learning curve of one run folder (``eval.jsonl`` + ``run.json``).

    Raises:
        InputError: the folder has no run.json or no evaluation with ``train_seconds``.
    """
    run = Path(run_dir)
    log, cfg_file = run / "eval.jsonl", run / "run.json"
    if not cfg_file.is_file() or not log.is_file():
        raise InputError(f"{str(run)!r} is not a training run with periodic evaluations (run.json, eval.jsonl)")
    repeat = int(json.loads(cfg_file.read_text())["config"].get("action_repeat", 1))
    rows = [json.loads(line) for line in log.read_text().splitlines() if line.strip()]
    rows = [r for r in rows if "train_seconds" in r]
    if not rows:
        raise InputError(f"{str(log)!r} holds no evaluation with train_seconds (written before learning curves)")
    rows.sort(key=lambda r: r["step"])
    cis = [_pooled_ci(r) for r in rows]
    warm = run / "warm_start.json"  # the teacher's collection is env steps too: the curve starts after them
    offset = int(json.loads(warm.read_text())["decisions"]) * repeat if warm.is_file() else 0
    return Curve(label or run.name, np.array([r["step"] * repeat + offset for r in rows], dtype=float),
                 np.array([r["train_seconds"] for r in rows], dtype=float),
                 np.array([r["win_rate"] for r in rows], dtype=float),
                 np.array([c[0] for c in cis]), np.array([c[1] for c in cis]), int(rows[-1]["episodes"]))


def _pooled_ci(row: dict) -> tuple[float, float]:
    """The 95% Wilson interval of all opponents' episodes together."""
    from vistrack.baselines.evaluation.stats import wilson

    ops = row["opponents"].values()
    return wilson(sum(int(o["wins"]) for o in ops), sum(int(o["episodes"]) for o in ops))


def curves_figure(curves: Sequence[Curve], path: str | Path, title: str, *, ylabel: str = "escape rate",
                  peers: Sequence[tuple[str, float]] = ()) -> Path:
    """Two panels (against env steps, against learning wall time); `peers`: horizontal reference lines."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10.5, 4.0), dpi=110, sharey=True)
    for ax, xname in zip(axes, ("env_steps", "seconds"), strict=True):
        for k, c in enumerate(curves):
            x = getattr(c, xname) / (1e3 if xname == "env_steps" else 60.0)
            color = f"C{k % 10}"
            ax.plot(x, c.rate, marker="o", ms=3, color=color, label=c.label)
            ax.fill_between(x, c.lo, c.hi, color=color, alpha=0.12, lw=0)
        for j, (name, value) in enumerate(peers):
            ax.axhline(value, color="0.3", lw=0.9, ls=("--", ":", "-.")[j % 3], label=name)
        ax.set_xlabel("env steps (thousands)" if xname == "env_steps" else "learning wall time (min)")
        ax.set_ylim(0, 1)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel(f"{ylabel} (fixed eval seeds, 95% band)")
    axes[1].legend(fontsize=7, loc="lower right")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    plt.close(fig)
    return out
