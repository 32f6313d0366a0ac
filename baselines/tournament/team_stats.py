"""Team leaderboard: statistics of the team settings (n pursuers x m evaders) of a tournament.

Per matchup (setting, pursuer policy, evader policy) over its n episodes, each with a
two-sided 95% Student-t interval over the episodes (`vistrack.baselines.evaluation.stats`),
clipped to the quantity's range:

- tracked time per evader (s): the episode's mean over its evaders of each one's tracked time
  (the row's ``tracking_time``), in [0, horizon];
- time to the first loss (s): the smallest tracked time among the evaders that escaped; in an
  episode where none escaped, the whole episode (the horizon): a censored value, so the mean is
  a lower bound on the true mean time to a first loss. In [0, horizon];
- still tracked at the end: the fraction of the episode's evaders that never escaped, in [0, 1].

Rows of one-evader settings (no ``evader_times``) count as one evader: its time, and 0 or 1.
"""

from __future__ import annotations

import csv
import math
import os
from collections import defaultdict
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from vistrack.baselines.evaluation.stats import t_interval

Interval = tuple[float, float, float]
"""(mean, low, high); low = high = nan for one episode."""


@dataclass(frozen=True)
class TeamStats:
    """Statistics of one matchup in one team setting (see the module docstring)."""

    map: str
    pursuer: str
    evader: str
    n: int
    tracked: Interval
    first_loss: Interval
    still_tracked: Interval


def episode_values(row: dict[str, Any], horizon: float) -> tuple[float, float, float]:
    """(tracked time per evader, time to the first loss, fraction still tracked) of one row."""
    times = row.get("evader_times")
    if times is None:
        t = float(row["tracking_time"])
        lost = row["winner"] == "evader"
        return t, t if lost else horizon, 0.0 if lost else 1.0
    gone = row["escaped"]
    lost = [float(times[e]) for e in times if gone[e]]
    return (float(row["tracking_time"]), min(lost) if lost else horizon,
            sum(not g for g in gone.values()) / len(gone))


def _clipped(values: Sequence[float], top: float) -> Interval:
    mean, lo, hi = t_interval(values)
    return (mean, lo, hi) if math.isnan(lo) else (mean, max(lo, 0.0), min(hi, top))


def team_stats(rows: Iterable[dict[str, Any]], horizon: float,
               labels: Iterable[str] | None = None) -> list[TeamStats]:
    """One `TeamStats` per (map, pursuer, evader) of `rows`, sorted; only maps in `labels` if given."""
    keep = None if labels is None else set(labels)
    groups: dict[tuple[str, str, str], list[tuple[float, float, float]]] = defaultdict(list)
    for r in rows:
        if keep is None or r["map"] in keep:
            groups[(r["map"], r["pursuer"], r["evader"])].append(episode_values(r, horizon))
    return [TeamStats(m, p, e, len(v), _clipped([x[0] for x in v], horizon),
                      _clipped([x[1] for x in v], horizon), _clipped([x[2] for x in v], 1.0))
            for (m, p, e), v in sorted(groups.items())]


def _fmt(iv: Interval, digits: int = 1, percent: bool = False) -> str:
    k = 100.0 if percent else 1.0
    unit = "%" if percent else ""
    ci = "" if math.isnan(iv[1]) else f" [{iv[1] * k:.{digits}f}, {iv[2] * k:.{digits}f}]"
    return f"{iv[0] * k:.{digits}f}{unit}{ci}"


def markdown(stats: Sequence[TeamStats], *, title: str = "Team leaderboard", notes: Sequence[str] = ()) -> str:
    """The team leaderboard as Markdown: one table per setting, pursuer policies by worst case."""
    lines = [f"# {title}", "", *[f"{n}  " for n in notes], "",
             ("Per setting and matchup, over the episodes: mean tracked time per evader (s), mean time "
              "to the first loss (s; the horizon in episodes without a loss, so a lower bound), and the "
              "fraction of evaders still tracked at the end; each with its 95% Student-t interval. "
              "Rows are sorted by the pursuer policy's worst case over the evaders (lowest tracked "
              "time per evader), best first."), ""]
    for m in sorted({s.map for s in stats}):
        ms = [s for s in stats if s.map == m]
        worst = {p: min(s.tracked[0] for s in ms if s.pursuer == p) for p in {s.pursuer for s in ms}}
        ms.sort(key=lambda s: (-worst[s.pursuer], s.pursuer, s.evader))
        lines += [f"## Setting `{m}`", "", f"Episodes per matchup: {', '.join(map(str, sorted({s.n for s in ms})))}.",
                  "", "| pursuers | evaders | tracked per evader (s) | first loss (s) | still tracked at end |",
                  "|---|---|---|---|---|"]
        lines += [f"| `{s.pursuer}` | `{s.evader}` | {_fmt(s.tracked)} | {_fmt(s.first_loss)} | "
                  f"{_fmt(s.still_tracked, 0, percent=True)} |" for s in ms]
        lines += [""]
    return "\n".join(lines)


def write(stats: Sequence[TeamStats], folder: str | os.PathLike[str], **kwargs: Any) -> tuple[Path, Path]:
    """team_leaderboard.md and team_leaderboard.csv in `folder`; returns their paths."""
    md, path_csv = Path(folder) / "team_leaderboard.md", Path(folder) / "team_leaderboard.csv"
    md.write_text(markdown(stats, **kwargs), encoding="utf-8")
    cols = ["map", "pursuer", "evader", "n"] + [f"{q}_{k}" for q in ("tracked", "first_loss", "still_tracked")
                                                for k in ("mean", "low", "high")]
    with open(path_csv, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(cols)
        for s in stats:
            d = asdict(s)
            vals = [d["map"], d["pursuer"], d["evader"], d["n"], *d["tracked"], *d["first_loss"], *d["still_tracked"]]
            w.writerow(["" if isinstance(v, float) and math.isnan(v) else (f"{v:.6g}" if isinstance(v, float) else v)
                        for v in vals])
    return md, path_csv
