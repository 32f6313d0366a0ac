"""What one `team-mpc` decision costs, against its peer measured in the same run: one `field-time` decision.

Plays `--episodes` seeded worlds of an n x 1 setting (seeds 0..N-1, `team_goals.play`: one
`BatchTrackingEnv`, batched policies) for `--max-cycles` steps, once with `field-time xn` (n
independent `field-time` pursuers) and once with `team-mpc`, against each evader of `--evaders`,
interleaved over `--rounds` rounds. Per line-up it prints the pursuers' CPU seconds (this process's,
which other jobs' load inflates far less than wall time) per team decision of one world (live
worlds summed over the steps), the best of the rounds, and `team-mpc`'s ratio to one `field-time`
decision (the independent line-up's cost / n) of the same round and evader. It also prints the
still-tracked fraction of each play, so that two code versions can be checked to play alike.

    python scripts/bench_team_mpc.py --setting pillars:2x1 --evaders team-split to-corner
"""

from __future__ import annotations

import argparse

import numpy as np
from benchtools import load, machine


def main() -> None:
    from vistrack.baselines.layouts import setting_arg

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--setting", type=setting_arg, default="pillars:2x1", help="MAP:Nx1 (team-mpc plays one evader)")
    ap.add_argument("--evaders", nargs="+", default=["team-split", "to-corner", "tangent"])
    ap.add_argument("--episodes", type=int, default=64)
    ap.add_argument("--max-cycles", type=int, default=200)
    ap.add_argument("--rounds", type=int, default=1)
    args = ap.parse_args()
    map_name, nm = args.setting.split(":")  # checked by setting_arg
    n, m = (int(x) for x in nm.split("x"))
    if m != 1 or n < 2:
        ap.error(f"--setting: team-mpc plays n x 1 with n >= 2, got {args.setting!r}")
    import torch

    torch.set_num_threads(1)
    from team_goals import play
    from tqdm import tqdm

    import vistrack.baselines  # noqa: F401  (registers the learned policies)

    print(machine())
    print(load())
    best: dict[tuple[str, str], float] = {}
    ratio: dict[str, list[float]] = {}
    for r in range(args.rounds):
        for ev in args.evaders:
            per = {}
            for lab, pol in ((f"field-time x{n}", "field-time"), ("team-mpc", "team-mpc")):
                with tqdm(total=args.max_cycles, desc=f"round {r} {lab} vs {ev}", leave=False) as bar:
                    got = play(map_name, n, n, 1, pol, ev, args.episodes, args.max_cycles, bar)
                per[lab] = got["pursuer_cpu_s"] / got["decisions"]
                best[(lab, ev)] = min(best.get((lab, ev), np.inf), per[lab])
                print(f"round {r} {lab} vs {ev}: {1e3 * per[lab]:.3f} ms per world-decision, still tracked "
                      f"{100 * np.mean(got['still']):.1f}% ({got['decisions']} world-decisions)", flush=True)
            ratio.setdefault(ev, []).append(per["team-mpc"] / (per[f"field-time x{n}"] / n))
    print(load())
    print(f"\n{args.setting}, {args.episodes} worlds, {args.max_cycles} steps; CPU ms per team decision of one world "
          f"(best of {args.rounds}); ratio: team-mpc / one field-time decision of the same round (best)\n")
    print(f"| evader | field-time x{n} | one field-time | team-mpc | team-mpc / one field-time |")
    print("|---|---|---|---|---|")
    for ev in args.evaders:
        ft, mpc = best[(f"field-time x{n}", ev)], best[("team-mpc", ev)]
        print(f"| `{ev}` | {1e3 * ft:.3f} | {1e3 * ft / n:.3f} | {1e3 * mpc:.3f} | {min(ratio[ev]):.0f}x |")


if __name__ == "__main__":
    main()
