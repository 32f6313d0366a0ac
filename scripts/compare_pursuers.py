"""Pursuers against evaders on a population run's held-out paired starts, with 95% intervals.

    .venv/bin/python scripts/compare_pursuers.py --map pillars --episodes 100 \\
        --pursuers greedy ppo-pursuer-population --evaders tangent to-corner waypoints random

Every matchup plays the seeds `vistrack population` evaluates on (4,000,000 on, never a training
seed) from the same starts, as one batch (`vistrack.baselines.sb3.population_eval.play_matchup`).
Prints, per pursuer, the mean tracking time [95% t interval] and the escape rate [95% Wilson
interval] against each evader, and its worst case over them (with its interval), then how the
first pursuer's worst case compares with each other's ("better, intervals separated", ...) and
their difference with a 95% paired bootstrap interval over the starts (each resample picks each
pursuer's worst evader anew: `population_eval.worst_case_gap`), the matchups played, the wall time
and the load average.

``--store DIR`` keeps the matchups in ``DIR/matchups.jsonl`` (a population run folder played on the
same `--episodes`, e.g. the run being compared): the matchups found there are not played again
(the same pursuer, evader and seeds give the same rows), those played are appended.

``--reuse DIR`` takes the episodes of ``DIR/matchups.jsonl`` played on fewer episodes (the first
seeds of these: e.g. a run evaluated on 400 starts, compared here on 1000): a matchup found there
keeps them and plays only the seeds after them (an episode depends on its own seed only, its start
and both policies' seeds; `population_eval.prefix_rows`).

``--markdown FILE`` writes the table with one row per evader and one column per pursuer, the
worst cases and the verdicts.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path
from typing import Any

import torch

from vistrack.baselines.reports.population_report import verdict
from vistrack.baselines.sb3.adapters import live_env_kwargs
from vistrack.baselines.sb3.population_config import PopulationConfig, eval_seeds
from vistrack.baselines.sb3.population_eval import (
    MatchupStats,
    MatchupStore,
    display_name,
    play_extending,
    prefix_rows,
    stats_of,
    worst_case_gap,
)
from vistrack.baselines.sb3.train import env_kwargs
from vistrack.baselines.sb3.train_config import TrainConfig
from vistrack.envs.errors import InputError
from vistrack.policies.starts import sample_starts


def _cell(s: MatchupStats) -> str:
    lo, hi = s.tracking_time_ci
    return f"{s.tracking_time:.2f} [{lo:.2f}, {hi:.2f}] / {100 * s.escape_rate:.0f}%"


def _worst(s: MatchupStats) -> str:
    lo, hi = s.tracking_time_ci
    return f"**{s.tracking_time:.2f}** [{lo:.2f}, {hi:.2f}] (`{s.evader}`)"


def markdown(pursuers: list[str], evaders: list[str], table: dict[tuple[str, str], MatchupStats],
             worsts: dict[str, MatchupStats], header: str,
             gaps: dict[str, tuple[float, float, float]] | None = None) -> str:
    """One row per evader, one column per pursuer; the worst cases; the first pursuer's verdicts
    and, in `gaps`, its worst case minus each other's with the paired bootstrap interval."""
    names = [display_name(p) for p in pursuers]
    lines = [header, "", "| evader | " + " | ".join(f"`{n}`" for n in names) + " |", "|---|" + "---|" * len(names)]
    for e in dict.fromkeys(evaders):
        lines.append(f"| `{display_name(e)}` | " + " | ".join(_cell(table[(p, e)]) for p in pursuers) + " |")
    lines.append("| **worst case** | " + " | ".join(_worst(worsts[p]) for p in pursuers) + " |")
    first, *others = pursuers
    lines += ["", f"| pursuer | worst case | by | verdict for `{display_name(first)}` | `{display_name(first)}`'s "
              "worst case minus this one's [95% paired bootstrap] |", "|---|---|---|---|---|"]
    for p in pursuers:
        w = worsts[p]
        v = "" if p == first else verdict(worsts[first].to_dict(), w.to_dict())
        lo, hi = w.tracking_time_ci
        g = (gaps or {}).get(p)
        gap = f"{g[0]:+.2f} s [{g[1]:+.2f}, {g[2]:+.2f}]" if g else ""
        lines.append(f"| `{display_name(p)}` | {w.tracking_time:.2f} [{lo:.2f}, {hi:.2f}] | `{w.evader}` | {v} | {gap} |")
    return "\n".join(lines) + "\n"


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--map", default="pillars")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--pursuers", nargs="+", required=True)
    parser.add_argument("--evaders", nargs="+", default=["tangent", "to-corner", "waypoints", "random"])
    parser.add_argument("--store", default=None, metavar="DIR",
                        help="read and append matchups in DIR/matchups.jsonl (a population run folder)")
    parser.add_argument("--reuse", default=None, metavar="DIR",
                        help="keep the episodes of DIR/matchups.jsonl played on the first of these seeds")
    parser.add_argument("--markdown", default=None, metavar="FILE", help="write the table (evader rows) to FILE")
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes must be >= 1, got {args.episodes}")
    torch.set_num_threads(1)
    import vistrack.baselines  # noqa: F401  (registers the learned policies)

    t0, load0 = time.perf_counter(), os.getloadavg()
    config = PopulationConfig(map=args.map, episodes=args.episodes)
    live = live_env_kwargs(env_kwargs(TrainConfig(role="pursuer", against=config.pool, map=config.map)))
    seeds = eval_seeds(config)
    starts = sample_starts(live, seeds)
    store, reuse = None, {}
    try:
        if args.store is not None:
            store = MatchupStore(Path(args.store), seeds)
        if args.reuse is not None:
            reuse = prefix_rows(Path(args.reuse), seeds)
    except InputError as exc:
        parser.error(f"--store/--reuse: {exc}")
    header = (f"{args.map}, {len(seeds)} held-out paired starts (seeds {seeds[0]}..{seeds[-1]}): mean tracking "
              "time s [95% t] / escapes [95% Wilson]")
    print(header)
    print("| pursuer | " + " | ".join(f"`{display_name(e)}`" for e in args.evaders) + " | worst case |")
    print("|---|" + "---|" * (len(args.evaders) + 1))
    worsts: dict[str, MatchupStats] = {}
    table: dict[tuple[str, str], MatchupStats] = {}
    played = 0
    raw: dict[tuple[str, str], list[float]] = {}
    gaps: dict[str, tuple[float, float, float]] = {}
    for p in args.pursuers:
        cells, worst = [], None
        for e in args.evaders:
            key = (display_name(p), display_name(e))
            if store is not None and store.has(p, e):
                s = store.stats(p, e)
            else:
                times, escaped = play_extending(p, e, live, seeds, starts, reuse.get(key))
                played += 1
                if store is not None:
                    store.add(p, e, times, escaped)
                row: dict[str, Any] = {"pursuer": key[0], "evader": key[1], "times": times, "escaped": escaped}
                s = stats_of(row)
            raw[(p, e)] = store.rows[key]["times"] if store is not None else row["times"]
            table[(p, e)] = s
            cells.append(_cell(s))
            worst = s if worst is None or s.tracking_time < worst.tracking_time else worst
        assert worst is not None
        worsts[p] = worst
        print(f"| `{display_name(p)}` | " + " | ".join(cells) + f" | {_worst(worst)} |", flush=True)
    first, *others = args.pursuers
    for p in others:  # the first pursuer's worst case against each other's (intervals; paired bootstrap)
        mine = {e: raw[(first, e)] for e in args.evaders}
        gap, lo, hi = worst_case_gap(mine, {e: raw[(p, e)] for e in args.evaders})
        gaps[p] = (gap, lo, hi)
        print(f"{display_name(first)} vs {display_name(p)}: {verdict(worsts[first].to_dict(), worsts[p].to_dict())}; "
              f"worst-case gap {gap:+.2f} s [{lo:+.2f}, {hi:+.2f}] (95% paired bootstrap over the starts)")
    load1 = os.getloadavg()
    print(f"{played} matchups played ({len(table) - played} read from --store) in {time.perf_counter() - t0:.0f} s; "
          f"load average {load0[0]:.1f} at start, {load1[0]:.1f} at end (15 min: {load1[2]:.1f})")
    if args.markdown:
        Path(args.markdown).write_text(markdown(args.pursuers, args.evaders, table, worsts, header, gaps))
        print(f"table: {args.markdown}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
