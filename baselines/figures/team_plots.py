"""Team figures: a heatmap of the team matchups (pursuer line-ups x evaders, one panel per setting).

Input: the rows of `scripts/team_goals.py` (one per matchup: "setting", "pursuers", "evader" and
the per-episode lists "tracked" (s per evader) and "still" (fraction of evaders still tracked at
the end)). A cell is the mean over the episodes, annotated with its 95% Student-t interval
(`vistrack.baselines.evaluation.stats`); the colour scale is shared by the panels. Each panel's
last column is the line-up's worst case over the evaders.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from vistrack.baselines.evaluation.stats import t_interval

METRICS = {"tracked": ("tracked time per evader (s)", 1.0, "{:.1f}"),
           "still": ("evaders still tracked at the end (%)", 100.0, "{:.0f}")}


def team_heatmap(rows: Sequence[Mapping[str, Any]], path: str | os.PathLike[str], *, metric: str = "tracked",
                 settings: Sequence[str] | None = None) -> None:
    """Draw the heatmap of `rows` (see the module docstring) to `path` (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    label, scale, fmt = METRICS[metric]
    settings = list(settings or dict.fromkeys(r["setting"] for r in rows))
    cols = min(2, len(settings))
    rows_n = -(-len(settings) // cols)
    fig, grid_axes = plt.subplots(rows_n, cols, figsize=(5.6 * cols, 3.3 * rows_n), squeeze=False,
                                  layout="constrained")
    axes = grid_axes.reshape(1, -1)
    for ax in axes[0][len(settings):]:
        ax.set_axis_off()
    top = max(scale * float(np.mean(r[metric])) for r in rows) or 1.0
    im = None
    for ax, setting in zip(axes[0][:len(settings)], settings, strict=True):
        sub = [r for r in rows if r["setting"] == setting]
        lineups = list(dict.fromkeys(r["pursuers"] for r in sub))
        evaders = list(dict.fromkeys(r["evader"] for r in sub))
        cell = {(r["pursuers"], r["evader"]): r for r in sub}
        grid = np.full((len(lineups), len(evaders) + 1), np.nan)
        for i, lu in enumerate(lineups):
            for j, ev in enumerate(evaders):
                if (lu, ev) in cell:
                    grid[i, j] = scale * float(np.mean(cell[(lu, ev)][metric]))
            grid[i, -1] = np.nanmin(grid[i, :-1])
        im = ax.imshow(grid, cmap="viridis", vmin=0.0, vmax=top, aspect="auto")
        for i, lu in enumerate(lineups):
            for j in range(len(evaders) + 1):
                if np.isnan(grid[i, j]):
                    continue
                text = fmt.format(grid[i, j])
                if j < len(evaders):
                    _, lo, hi = t_interval([scale * v for v in cell[(lu, evaders[j])][metric]])
                    text += f"\n[{fmt.format(lo)}, {fmt.format(hi)}]"
                ax.text(j, i, text, ha="center", va="center", fontsize=7,
                        color="black" if grid[i, j] > 0.6 * top else "white")
        ax.set_xticks(range(len(evaders) + 1), [*evaders, "worst"], rotation=30, ha="right", fontsize=8)
        ax.set_yticks(range(len(lineups)), lineups, fontsize=8)
        ax.set_title(f"{setting} ({len(sub[0][metric])} episodes each)", fontsize=9)
    assert im is not None
    fig.colorbar(im, ax=axes[0].tolist(), label=label, shrink=0.8)
    fig.savefig(path, dpi=130, bbox_inches="tight")
    plt.close(fig)
