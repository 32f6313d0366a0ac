"""Pursuers against evaders on a population run's held-out paired starts, with 95% intervals.

    .venv/bin/python scripts/compare_pursuers.py --map pillars --episodes 100 \\
        --pursuers greedy ppo-pursuer-population --evaders tangent to-corner waypoints random

Every matchup plays the seeds `vistrack population` evaluates on (4,000,000 on, never a training
seed) from the same starts, as one batch (`vistrack.baselines.sb3.population_eval.play_matchup`).
Prints, per pursuer, the mean tracking time [95% t interval] and the escape rate [95% Wilson
interval] against each evader, and its worst case over them (with its interval), then how the
first pursuer's worst case compares with each other's ("better, intervals separated", ...).

``--store DIR`` keeps the matchups in ``DIR/matchups.jsonl`` (a population run folder played on the
same `--episodes`, e.g. the run being compared): the matchups found there are not played again
(the same pursuer, evader and seeds give the same rows), those played are appended.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import torch

from vistrack.baselines.reports.population_report import verdict
from vistrack.baselines.sb3.adapters import live_env_kwargs
from vistrack.baselines.sb3.population_config import PopulationConfig, eval_seeds
from vistrack.baselines.sb3.population_eval import MatchupStore, display_name, play_matchup, stats_of
from vistrack.baselines.sb3.train import env_kwargs
from vistrack.baselines.sb3.train_config import TrainConfig
from vistrack.envs.errors import InputError
from vistrack.policies.starts import sample_starts


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--map", default="pillars")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--pursuers", nargs="+", required=True)
    parser.add_argument("--evaders", nargs="+", default=["tangent", "to-corner", "waypoints", "random"])
    parser.add_argument("--store", default=None, metavar="DIR",
                        help="read and append matchups in DIR/matchups.jsonl (a population run folder)")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    import vistrack.baselines  # noqa: F401  (registers the learned policies)

    config = PopulationConfig(map=args.map, episodes=args.episodes)
    live = live_env_kwargs(env_kwargs(TrainConfig(role="pursuer", against=config.pool, map=config.map)))
    seeds = eval_seeds(config)
    starts = sample_starts(live, seeds)
    store = None
    if args.store is not None:
        try:
            store = MatchupStore(Path(args.store), seeds)
        except InputError as exc:
            parser.error(f"--store: {exc}")
    print(f"{args.map}, {len(seeds)} held-out paired starts (seeds {seeds[0]}..{seeds[-1]}): mean tracking time s "
          "[95% t] / escapes [95% Wilson]")
    print("| pursuer | " + " | ".join(f"`{display_name(e)}`" for e in args.evaders) + " | worst case |")
    print("|---|" + "---|" * (len(args.evaders) + 1))
    worsts = {}
    for p in args.pursuers:
        cells, worst = [], None
        for e in args.evaders:
            if store is not None and store.has(p, e):
                s = store.stats(p, e)
            else:
                times, escaped = play_matchup(p, e, live, seeds, starts)
                if store is not None:
                    store.add(p, e, times, escaped)
                s = stats_of({"pursuer": display_name(p), "evader": display_name(e), "times": times,
                              "escaped": escaped})
            lo, hi = s.tracking_time_ci
            cells.append(f"{s.tracking_time:.2f} [{lo:.2f}, {hi:.2f}] / {100 * s.escape_rate:.0f}%")
            worst = s if worst is None or s.tracking_time < worst.tracking_time else worst
        assert worst is not None
        worsts[p] = worst
        lo, hi = worst.tracking_time_ci
        print(f"| `{display_name(p)}` | " + " | ".join(cells) + f" | **{worst.tracking_time:.2f}** [{lo:.2f}, {hi:.2f}] "
              f"(`{worst.evader}`) |", flush=True)
    first, *others = args.pursuers
    for p in others:  # the first pursuer's worst case against each other's (intervals)
        print(f"{display_name(first)} vs {display_name(p)}: {verdict(worsts[first].to_dict(), worsts[p].to_dict())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
