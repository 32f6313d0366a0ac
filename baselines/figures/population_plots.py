"""The population run's figure: each generation's learned pursuer's worst case over the evader pool.

x: generation (1, 2, ...); y: mean tracking time in s of the pursuer's worst matchup over the pool
at the end of that generation (scripted evaders and every best response so far), with its 95%
Student-t interval as an error bar; the analytic pursuers' worst cases over the same pool drawn
the same way beside each generation; the best-response evaders' tracking time against the
generation's pursuer (what the newest attack leaves it) as open markers.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any


def _bar(ax: Any, x: float, row: Mapping[str, Any], **kw: Any) -> None:
    m = row["tracking_time"]
    lo, hi = row["tracking_time_ci"]
    ax.errorbar([x], [m], yerr=[[m - lo], [hi - m]], capsize=3, **kw)


def worst_case_figure(generations: Sequence[Mapping[str, Any]], path: Path, title: str) -> None:
    """Draw the worst case per generation (see the module docstring) into `path` (PNG)."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=110)
    analytic = sorted({p for g in generations for p in g["analytic_worst_case"]})
    width = 0.5 / max(1, len(analytic))
    colours = plt.get_cmap("tab10")
    for i, g in enumerate(generations):
        x = float(g["generation"])
        _bar(ax, x, g["pursuer_worst_case"], fmt="o", color="k", ms=7,
             label="learned pursuer (worst case)" if i == 0 else None)
        for j, p in enumerate(analytic):
            _bar(ax, x + (j + 1) * width, g["analytic_worst_case"][p], fmt="s", color=colours(j + 1), ms=5,
                 label=f"{p} (worst case)" if i == 0 else None)
        for k, r in enumerate(g["responders_vs_pursuer"]):
            _bar(ax, x - 0.12, r, fmt="v", mfc="none", color="0.45", ms=6,
                 label="best-response evader vs it" if i == 0 and k == 0 else None)
    ax.set_xticks([float(g["generation"]) for g in generations])
    ax.set_xlabel("generation")
    ax.set_ylabel("mean tracking time (s), 95% interval")
    ax.set_title(title, fontsize=9)
    ax.set_ylim(bottom=0)
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def pursuer_curves_figure(curves: Sequence[Mapping[str, Any]], peers: Sequence[Mapping[str, Any]], path: Path,
                          title: str) -> Path:
    """Learning curves of pursuers: worst case over an evader pool against env steps and wall time.

    Args:
        curves: one mapping per run: "label", "env_steps", "seconds" (learning seconds, warm start
            included), "worst" (mean tracking time of the worst matchup at each evaluation, s),
            "lo", "hi" (its 95% Student-t interval).
        peers: fixed pursuers on the same evaluation seeds and pool: "label", "worst", "lo", "hi"
            (drawn as horizontal lines with their intervals as bands).
        path: the PNG to write.
        title: the figure's title.
    """
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10.5, 4.0), dpi=110, sharey=True)
    colours = plt.get_cmap("tab10")
    for ax, key, xlabel in ((axes[0], "env_steps", "env steps"), (axes[1], "seconds", "learning wall time (s)")):
        for i, c in enumerate(curves):
            ax.plot(c[key], c["worst"], "o-", color=colours(i), ms=3, label=c["label"])
            ax.fill_between(c[key], c["lo"], c["hi"], color=colours(i), alpha=0.15)
        for j, p in enumerate(peers):
            colour = colours(len(curves) + j)
            ax.axhline(p["worst"], color=colour, ls=("--", ":", "-.")[j % 3], lw=1.2, label=f"{p['label']} (same seeds)")
            ax.axhspan(p["lo"], p["hi"], color=colour, alpha=0.05)
        ax.set_xlabel(xlabel)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("worst case over the pool: mean tracking time (s)")
    axes[1].legend(fontsize=7, loc="best")
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path
