"""Tournament figures: a pursuer x evader heatmap per map, and which matchups are interesting.

Heatmap cells show the mean tracking time (s; colour from 0 to the horizon) and the
escape rate; matchups not played on a map (a policy restricted to other maps) are grey,
and so are those an unfinished run has not played yet ("pending").

"Interesting" matchups of a map, in order: the champions' matchup (the best pursuer by
worst case against the best evader by best case), then the most contested ones (escape
rate closest to 1/2, ties by the wider confidence interval). Their median episodes are
the GIFs leaderboard.md links; the GIFs themselves are drawn by `episode_gif`.
"""

from __future__ import annotations

import math
import os
from collections.abc import Collection, Mapping, Sequence
from typing import Any

import numpy as np

from vistrack.baselines.tournament.leaderboard import MatchupStats, rank_evaders, rank_pursuers, short


def heatmap(stats: Sequence[MatchupStats], map_label: str, path: str | os.PathLike[str], *,
            pursuers: Sequence[str], evaders: Sequence[str], horizon: float,
            pending: Collection[tuple[str, str]] = ()) -> None:
    """Write the pursuer x evader heatmap PNG of one map.

    Args:
        pending: (pursuer, evader) matchups planned but without episodes yet (an unfinished
            run): drawn grey and marked "pending" (other empty cells: "—", not played).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    by_key = {(s.pursuer, s.evader): s for s in stats if s.map == map_label}
    shown = set(by_key) | set(pending)
    ps = [p for p in pursuers if any(k[0] == p for k in shown)]
    es = [e for e in evaders if any(k[1] == e for k in shown)]
    grid = np.full((len(ps), len(es)), np.nan)
    for i, p in enumerate(ps):
        for j, e in enumerate(es):
            if (s := by_key.get((p, e))) is not None:
                grid[i, j] = s.mean
    fig, ax = plt.subplots(figsize=(1.6 + 1.25 * len(es), 1.2 + 0.55 * len(ps)), dpi=100)
    cmap = matplotlib.colormaps["viridis"].with_extremes(bad="#d0d0d0")
    im = ax.imshow(np.ma.masked_invalid(grid), cmap=cmap, vmin=0.0, vmax=horizon, aspect="auto")
    for i, p in enumerate(ps):
        for j, e in enumerate(es):
            s = by_key.get((p, e))
            if s is None:
                ax.text(j, i, "pending" if (p, e) in pending else "—", ha="center", va="center", fontsize=8,
                        color="#555555")
                continue
            dark = s.mean < 0.6 * horizon
            ax.text(j, i, f"{s.mean:.1f}\n{s.escape_rate:.0%} esc", ha="center", va="center",
                    fontsize=7.5, color="white" if dark else "black")
    ax.set_xticks(range(len(es)), [short(e) for e in es], rotation=30, ha="right", fontsize=8)
    ax.set_yticks(range(len(ps)), [short(p) for p in ps], fontsize=8)
    ax.set_xlabel("evader")
    ax.set_ylabel("pursuer")
    n = sorted({s.n for s in by_key.values()})
    ax.set_title(f"map {map_label}: mean tracking time ({'/'.join(map(str, n))} episodes)", fontsize=9)
    fig.colorbar(im, ax=ax, label="tracking time (s)", fraction=0.05, pad=0.02)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def interesting(stats: Sequence[MatchupStats], map_label: str, k: int) -> list[MatchupStats]:
    """The `k` most interesting matchups of a map (see the module docstring)."""
    ms = [s for s in stats if s.map == map_label]
    if not ms or k <= 0:
        return []
    p_best = rank_pursuers(stats, map_label)[0].pursuer
    e_best = rank_evaders(stats, map_label)[0].evader
    chosen = [s for s in ms if (s.pursuer, s.evader) == (p_best, e_best)] or [ms[0]]

    def contested(s: MatchupStats) -> tuple[float, float, str, str]:
        hw = 0.0 if math.isnan(s.half_width) else s.half_width
        return (abs(s.escape_rate - 0.5), -hw, s.pursuer, s.evader)

    for s in sorted(ms, key=contested):
        if len(chosen) >= k:
            break
        if (s.pursuer, s.evader) != (chosen[0].pursuer, chosen[0].evader):
            chosen.append(s)
    return chosen


def median_row(rows: Sequence[Mapping[str, Any]], s: MatchupStats) -> Mapping[str, Any]:
    """The episode row of a matchup whose tracking time is the (lower) median; ties by seed."""
    rs = sorted((r for r in rows if (r["map"], r["pursuer"], r["evader"]) == (s.map, s.pursuer, s.evader)),
                key=lambda r: (float(r["tracking_time"]), int(r["seed"])))
    if not rs:
        raise ValueError(f"no rows for {s.pursuer} vs {s.evader} on {s.map!r}")
    return rs[(len(rs) - 1) // 2]
