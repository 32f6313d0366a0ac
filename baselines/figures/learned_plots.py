"""Figures of the learned-policy report (docs/learned_report.md): the escape-ratio ECDF and the
cross-play heatmap. `cfg` is the report's config (`vistrack.baselines.reports.learned_report`):
its wedge_deg, speed_ratio, map, episodes, pursuers and evaders label the plots.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np


def ratio_figure(stress: Sequence[Mapping[str, Any]], path: Path, cfg: Any) -> None:
    """ECDF of escape time / T* per evader (no escape drawn at the right edge)."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=110)
    right = 3.0
    for run in stress:
        r = np.asarray([x for x in run["ratios"] if not math.isnan(x)])
        if not len(r):
            continue
        x = np.r_[0.9, np.sort(np.minimum(r, right))]
        ax.step(x, np.arange(len(x)) / (len(x) - 1), where="post", label=run["evader"])
    ax.axvline(1.0, color="k", lw=0.8, ls="--")
    ax.text(1.02, 0.03, "T*", fontsize=8)
    ax.set_xlim(0.9, right)
    ax.set_ylim(0, 1)
    ax.set_xlabel(f"escape time / T*  (no escape drawn at {right:g})")
    ax.set_ylabel("fraction of finite-T* starts")
    ax.set_title(f"corner pursuer vs evaders: wedge {cfg.wedge_deg:g} deg, v_e/v_p = {cfg.speed_ratio:g}")
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def matrix_figure(matrix: Sequence[Mapping[str, Any]], cfg: Any, path: Path) -> None:
    """Heatmap of escape rates, pursuers x evaders, with the rate in each cell."""
    import matplotlib.pyplot as plt

    rate = {(c["pursuer"], c["evader"]): c["escape_rate"] for c in matrix}
    grid = np.array([[rate[(p, e)] for e in cfg.evaders] for p in cfg.pursuers])
    fig, ax = plt.subplots(figsize=(1.6 + 0.95 * len(cfg.evaders), 1.6 + 0.55 * len(cfg.pursuers)), dpi=110,
                           layout="constrained")
    im = ax.imshow(grid, cmap="RdYlGn_r", vmin=0, vmax=1)
    for (i, j), v in np.ndenumerate(grid):
        ax.text(j, i, f"{100 * v:.0f}", ha="center", va="center", fontsize=8)
    ax.set_xticks(range(len(cfg.evaders)), cfg.evaders, rotation=35, ha="right", fontsize=8)
    ax.set_yticks(range(len(cfg.pursuers)), cfg.pursuers, fontsize=8)
    ax.set_title(f"evader escape rate (%) on {cfg.map}, {cfg.episodes} paired starts", fontsize=9)
    fig.colorbar(im, ax=ax, shrink=0.8, pad=0.02)
    fig.savefig(path)
    plt.close(fig)
