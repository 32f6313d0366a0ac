"""`vistrack population`: learned pursuers by iterated best response (see vistrack.baselines.sb3.population).

Every field of `vistrack.baselines.sb3.population_config.PopulationConfig` is a flag (tyro), plus
the run folder and the resume flag; the report (`vistrack.baselines.reports.population_report`)
is written into the run folder at the end (``--report-only`` rebuilds it from the folder alone).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated

import tyro

from vistrack.baselines.sb3.population_config import PopulationConfig

HELP = "train learned pursuers by iterated best response against a growing pool of evaders"


@dataclass(frozen=True)
class Args:
    """Train a pursuer against the evader pool, best-response evaders against it, repeat; report."""

    config: Annotated[PopulationConfig, tyro.conf.arg(name="")]
    out: str = "runs/population"
    """run folder (generations, models, matchups.jsonl, report.md/json, worst_case.png)"""
    resume: bool = False
    """continue the run in --out (finished models and matchups are kept; --generations may grow)"""
    progress: bool = True
    """show progress bars"""
    report_only: bool = False
    """only rebuild the report of the run in --out"""


def run(args: Args) -> int:
    from pathlib import Path

    from vistrack.baselines.reports.population_report import write_population_report
    from vistrack.baselines.sb3.population import run_population

    if not args.report_only:
        run_population(args.config, args.out, resume=args.resume, progress=args.progress)
    rep = write_population_report(args.out)
    print(f"report: {Path(args.out) / 'report.md'}")
    w = rep["final_worst_case"]
    print(f"final pursuer {rep['final_pursuer']}: worst case {w['tracking_time']:.2f} s "
          f"[{w['tracking_time_ci'][0]:.2f}, {w['tracking_time_ci'][1]:.2f}] by {w['evader']}")
    for p, v in rep["goal"].items():
        a = v["analytic_worst_case"]
        print(f"  vs {p}: worst case {a['tracking_time']:.2f} s [{a['tracking_time_ci'][0]:.2f}, "
              f"{a['tracking_time_ci'][1]:.2f}] by {a['evader']}: {v['verdict']}")
    return 0
