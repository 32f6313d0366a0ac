"""Leaderboard statistics from episode rows, written as Markdown and CSV.

Per matchup (map, pursuer, evader) over its n episodes:

- mean tracking time (s) with a two-sided 95% Student-t interval,
  mean +- t_{0.975, n-1} * s / sqrt(n) (s the sample standard deviation; undefined for
  n = 1, zero width when all episodes agree), clipped to [0, horizon] when the horizon
  (max_cycles * dt: tracking times cannot exceed it, the pursuer wins there) is given.
- escape rate: the fraction of episodes the evader won (broke line of sight).
- on corner maps, `ratio` = tracking time / min(T*, horizon), T* the corner game's guaranteed
  tracking time from the episode's start positions (so 1 means "exactly what the optimal
  pursuer guarantees"; an optimal pursuer never scores below 1 - dt / T*): its mean over the
  episodes the evader won (`mean_ratio`, None if it won none), the number of episodes held to
  the horizon (`censored`: the pursuer won, so the evader's escape time, and the ratio, is only
  known to exceed what the row says; averaging those in, e.g. 30 s / T* 2.74 s = 10.96, would
  inflate the mean with the horizon's choice), and the minimum over all episodes (`min_ratio`; a
  censored ratio is a lower bound, so the minimum stays a true lower bound).

Rankings, per map: pursuers by their worst case over the evaders (the lowest mean
tracking time: the quantity the paper's pursuer maximises; ties broken by the lower
worst-case escape rate, then by the higher mean over all evaders), evaders by their best
case over the pursuers (the lowest mean tracking time they force; ties by the higher
escape rate, then by the lower mean over all pursuers). The summary ranks pursuers
by the mean of their per-map worst cases over the maps they all play.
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
from vistrack.envs.errors import InputError


@dataclass(frozen=True)
class MatchupStats:
    """Statistics of one matchup on one map (see the module docstring)."""

    map: str
    pursuer: str
    evader: str
    n: int
    mean: float
    ci_low: float
    ci_high: float
    escape_rate: float
    mean_ratio: float | None  # over the uncensored episodes (the evader escaped)
    min_ratio: float | None
    censored: int | None = None  # episodes with a ratio held to the horizon (the pursuer won); None off corner maps

    @property
    def half_width(self) -> float:
        """Half the interval's width (nan for n = 1; of the clipped interval when clipped)."""
        return (self.ci_high - self.ci_low) / 2


def matchup_stats(rows: Iterable[dict[str, Any]], horizon: float | None = None) -> list[MatchupStats]:
    """One `MatchupStats` per (map, pursuer, evader) present in `rows`, sorted by that key.

    Args:
        rows: episode rows (map, pursuer, evader, seed, tracking_time, winner, optional ratio).
        horizon: if given, confidence intervals are clipped to [0, horizon].

    Raises:
        InputError: an episode (map, pursuer, evader, seed) given twice: never counted twice.
    """
    groups: dict[tuple[str, str, str], list[dict[str, Any]]] = defaultdict(list)
    seen: set[tuple[str, str, str, int]] = set()
    for r in rows:
        episode = (r["map"], r["pursuer"], r["evader"], int(r["seed"]))
        if episode in seen:
            raise InputError(f"episode {episode} (map, pursuer, evader, seed) twice in the rows: an "
                             "episode is never counted twice")
        seen.add(episode)
        groups[(r["map"], r["pursuer"], r["evader"])].append(r)
    out = []
    for (m, p, e), rs in sorted(groups.items()):
        mean, lo, hi = t_interval([float(r["tracking_time"]) for r in rs])
        if horizon is not None and not math.isnan(lo):
            lo, hi = max(lo, 0.0), min(hi, horizon)
        ratios = [float(r["ratio"]) for r in rs if r.get("ratio") is not None]
        escaped = [float(r["ratio"]) for r in rs if r.get("ratio") is not None and r["winner"] == "evader"]
        out.append(MatchupStats(
            map=m, pursuer=p, evader=e, n=len(rs), mean=mean, ci_low=lo, ci_high=hi,
            escape_rate=sum(r["winner"] == "evader" for r in rs) / len(rs),
            mean_ratio=math.fsum(escaped) / len(escaped) if escaped else None,
            min_ratio=min(ratios) if ratios else None, censored=len(ratios) - len(escaped) if ratios else None))
    return out


def _rank(stats: Sequence[MatchupStats], map_label: str, role: str) -> list[MatchupStats]:
    sign = -1.0 if role == "pursuer" else 1.0  # pursuers want long tracking, evaders short
    extreme: dict[str, MatchupStats] = {}
    means: dict[str, list[float]] = defaultdict(list)
    for s in stats:
        if s.map != map_label:
            continue
        name = s.pursuer if role == "pursuer" else s.evader
        means[name].append(s.mean)
        x = extreme.get(name)
        # the pursuer's worst case and the evader's best case are both the least tracking time
        if x is None or (s.mean, -s.escape_rate) < (x.mean, -x.escape_rate):
            extreme[name] = s
    avg = {n: math.fsum(v) / len(v) for n, v in means.items()}
    return sorted(extreme.values(), key=lambda s: (
        sign * s.mean, -sign * s.escape_rate, sign * avg[s.pursuer if role == "pursuer" else s.evader],
        s.pursuer if role == "pursuer" else s.evader))


def rank_pursuers(stats: Sequence[MatchupStats], map_label: str) -> list[MatchupStats]:
    """Per pursuer on one map, its worst-case matchup; best pursuer first.

    Order: the highest worst-case mean tracking time, then the lowest escape rate there,
    then the highest mean over all its evaders, then the name.
    """
    return _rank(stats, map_label, "pursuer")


def rank_evaders(stats: Sequence[MatchupStats], map_label: str) -> list[MatchupStats]:
    """Per evader on one map, its best-case matchup; best evader first.

    Order: the lowest best-case mean tracking time, then the highest escape rate there,
    then the lowest mean over all its pursuers, then the name.
    """
    return _rank(stats, map_label, "evader")


def write_csv(stats: Sequence[MatchupStats], path: str | os.PathLike[str]) -> None:
    """One line per matchup; empty cells for undefined values (CI with n = 1, ratios off corner maps)."""
    fields = [*MatchupStats.__dataclass_fields__, "ci_half_width"]
    with open(path, "w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=fields, lineterminator="\n")
        w.writeheader()
        for s in stats:
            d = {**asdict(s), "ci_half_width": s.half_width}
            w.writerow({k: "" if v is None or (isinstance(v, float) and math.isnan(v)) else
                        (f"{v:.6g}" if isinstance(v, float) else v) for k, v in d.items()})


def short(name: str) -> str:
    """A policy's display name: model paths by their file stem, registry names as they are."""
    return Path(name).stem if name.endswith(".zip") else name


def _fmt_t(s: MatchupStats) -> str:
    ci = "" if math.isnan(s.ci_low) else f" [{s.ci_low:.1f}, {s.ci_high:.1f}]"
    return f"{s.mean:.1f}{ci}"


def _order(present: Iterable[str], preferred: Sequence[str] | None) -> list[str]:
    present = set(present)
    head = [x for x in (preferred or []) if x in present]
    return head + sorted(present - set(head))


def _table(header: Sequence[str], body: Iterable[Sequence[str]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(row) + " |" for row in body]
    return lines


def summary_rankings(stats: Sequence[MatchupStats], maps: Sequence[str],
                     role: str) -> list[tuple[str, dict[str, MatchupStats], float | None]]:
    """Per policy of `role`, its per-map worst (pursuer) / best (evader) case and their mean.

    The mean is over every map and only for policies that play every map; those come first
    (pursuers: highest mean first; evaders: lowest first), then the rest by name.
    """
    rank = rank_pursuers if role == "pursuer" else rank_evaders
    per: dict[str, dict[str, MatchupStats]] = defaultdict(dict)
    for m in maps:
        for s in rank(stats, m):
            per[s.pursuer if role == "pursuer" else s.evader][m] = s
    out = [(name, cases, math.fsum(c.mean for c in cases.values()) / len(maps)
            if len(cases) == len(maps) else None) for name, cases in per.items()]
    sign = -1 if role == "pursuer" else 1
    return sorted(out, key=lambda x: (x[2] is None, sign * (x[2] or 0.0), x[0]))


def markdown(stats: Sequence[MatchupStats], *, title: str = "Tournament leaderboard",
             notes: Sequence[str] = (), maps: Sequence[str] | None = None,
             pursuers: Sequence[str] | None = None, evaders: Sequence[str] | None = None) -> str:
    """The leaderboard as Markdown: summary rankings, then per map the matrix and rankings."""
    maps = _order((s.map for s in stats), maps)
    lines = [f"# {title}", ""] + [f"{n}  " for n in notes]
    lines += ["", ("Cells: mean tracking time in s [95% confidence interval]; escape rate = fraction "
                   "of episodes the evader broke line of sight. Pursuers rank by their worst case over "
                   "evaders, evaders by their best case over pursuers."), ""]
    for role, what in (("pursuer", "worst case"), ("evader", "best case")):
        lines += [f"## {role.capitalize()}s by {what} (mean tracking time, s)", ""]
        ranked = summary_rankings(stats, maps, role)
        body = []
        for i, (name, cases, avg) in enumerate(ranked, 1):
            cells = [f"{cases[m].mean:.1f} ({short(cases[m].evader if role == 'pursuer' else cases[m].pursuer)})"
                     if m in cases else "—" for m in maps]
            body.append([str(i), f"`{short(name)}`", *cells, "—" if avg is None else f"{avg:.1f}"])
        lines += _table(["rank", role, *maps, "mean over maps"], body) + [""]
    by_key = {(s.map, s.pursuer, s.evader): s for s in stats}
    for m in maps:
        ms = [s for s in stats if s.map == m]
        ps = _order((s.pursuer for s in ms), pursuers)
        es = _order((s.evader for s in ms), evaders)
        n = sorted({s.n for s in ms})
        lines += [f"## Map `{m}`", "", f"Episodes per matchup: {', '.join(map(str, n))}.", ""]
        body = [[f"`{short(p)}`", *(f"{_fmt_t(s)} ({s.escape_rate:.0%})" if (s := by_key.get((m, p, e)))
                             else "—" for e in es)] for p in ps]
        lines += ["Mean tracking time (s) [95% CI] (escape rate), pursuer rows × evader columns:", ""]
        lines += _table(["pursuer \\ evader", *(f"`{short(e)}`" for e in es)], body) + [""]
        if any(s.min_ratio is not None for s in ms):
            body = [[f"`{short(p)}`", *(ratio_text(s) if (s := by_key.get((m, p, e))) and s.min_ratio is not None
                                        else "—" for e in es)] for p in ps]
            lines += ["Ratio of tracking time to min(T*, horizon), T* from the corner solver: mean over the "
                      "episodes the evader escaped (min over all episodes; held: episodes the pursuer held to "
                      "the horizon, whose ratio is censored and left out of the mean):", ""]
            lines += _table(["pursuer \\ evader", *(f"`{short(e)}`" for e in es)], body) + [""]
        body = [[str(i), f"`{short(s.pursuer)}`", f"`{short(s.evader)}`", _fmt_t(s), f"{s.escape_rate:.0%}"]
                for i, s in enumerate(rank_pursuers(stats, m), 1)]
        lines += ["Pursuers by worst case:", ""]
        lines += _table(["rank", "pursuer", "worst-case evader", "tracking time (s)", "escape rate"], body)
        body = [[str(i), f"`{short(s.evader)}`", f"`{short(s.pursuer)}`", _fmt_t(s), f"{s.escape_rate:.0%}"]
                for i, s in enumerate(rank_evaders(stats, m), 1)]
        lines += ["", "Evaders by best case:", ""]
        lines += _table(["rank", "evader", "best-case pursuer", "tracking time (s)", "escape rate"], body)
        lines += [""]
    return "\n".join(lines)


def ratio_text(s: MatchupStats) -> str:
    """"1.23 (min 1.01; 4 held)": the mean over escapes, the minimum, the censored count."""
    mean = "—" if s.mean_ratio is None else f"{s.mean_ratio:.2f}"
    held = f"; {s.censored} held" if s.censored else ""
    return f"{mean} (min {s.min_ratio:.2f}{held})"


def write_markdown(stats: Sequence[MatchupStats], path: str | os.PathLike[str], **kwargs: Any) -> None:
    Path(path).write_text(markdown(stats, **kwargs), encoding="utf-8")
