"""Write docs/learned_report.md and its figures: the shipped learned policies under test.

    .venv/bin/python scripts/make_learned_report.py                      # the committed report
    .venv/bin/python scripts/make_learned_report.py --episodes 20 --stress-episodes 50 --out runs/report

Part 1 plays the analytic corner pursuer against learned and scripted evaders (the stress
test: violations, escape time / T*); part 2 plays learned and scripted evaders against the
analytic, field, scripted and learned pursuers on the multi-obstacle map. All from paired
seeded starts; see `vistrack.baselines.reports.learned_report`.
"""

from __future__ import annotations

import argparse
import json
import time

from vistrack.baselines.reports.learned_report import ReportConfig, run_report, write


def main(argv: list[str] | None = None) -> None:
    d = ReportConfig()
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="docs", help="docs folder (the page and figures/ go there)")
    parser.add_argument("--episodes", type=int, default=d.episodes, help="episodes per cross-play cell")
    parser.add_argument("--stress-episodes", type=int, default=d.stress_episodes, help="stress starts per evader")
    parser.add_argument("--workers", type=int, default=d.workers, help="worker processes")
    parser.add_argument("--stress-evaders", nargs="+", default=list(d.stress_evaders))
    parser.add_argument("--pursuers", nargs="+", default=list(d.pursuers))
    parser.add_argument("--evaders", nargs="+", default=list(d.evaders))
    parser.add_argument("--results", default="runs/learned_report",
                        help="tournament folder of the cross-play (resumable; results.jsonl)")
    parser.add_argument("--json", default=None, help="also dump the raw numbers to this file")
    args = parser.parse_args(argv)
    cfg = ReportConfig(stress_evaders=tuple(args.stress_evaders), stress_episodes=args.stress_episodes,
                       pursuers=tuple(args.pursuers), evaders=tuple(args.evaders), episodes=args.episodes,
                       workers=args.workers)
    t0 = time.perf_counter()
    report = run_report(cfg, args.results, progress=True)
    page = write(report, args.out)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({k: v for k, v in report.items() if k != "config"}, fh, default=float)
    print(f"wrote {page} in {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
