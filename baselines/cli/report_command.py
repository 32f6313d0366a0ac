"""`vistrack report RUN_DIR`: rebuild a tournament's report from its results alone (or an exploitability
run's page from its exploit.json)."""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated

import tyro

from vistrack.baselines.reports.text import count
from vistrack.envs.errors import InputError

HELP = "rebuild a tournament's report.html (and leaderboard, heatmaps, GIFs) from its results folder"


@dataclass(frozen=True)
class Args:
    """Rebuild report.html, leaderboard.md/.csv, heatmaps and GIFs of a tournament folder from its
    config.json and results.jsonl (a finished, resumed, merged or still running run)."""

    run_dir: tyro.conf.Positional[Annotated[str, tyro.conf.arg(metavar="RUN_DIR")]]
    """the tournament's output folder (what `vistrack tournament --out` wrote), or an exploitability run's (`vistrack exploit --out`: its report.html from exploit.json)"""
    config: str | None = None
    """the TOML config that played it: its folder is where map and model files named by relative paths are looked for first (default: the folder the last report recorded; then the working directory and the run folder; a file counts only with the sha256 recorded in config.json)"""
    gifs: int | None = None
    """GIFs of interesting matchups per map (default: the last report's, else 2; 0 = none)"""
    matchup_gifs: int | None = None
    """GIFs of each matchup's most telling episodes (default: the last report's, else 1; 0 = none)"""
    workers: int | None = None
    """processes rendering GIFs (default: every core)"""
    progress: bool = True
    """show a progress bar while GIFs render"""


def run(args: Args) -> int:
    from vistrack.baselines.reports import exploit_report
    from vistrack.baselines.reports.tournament_report import write_report

    folder = Path(args.run_dir)
    if (folder / exploit_report.RESULT).is_file() and not (folder / "results.jsonl").exists():
        page = exploit_report.write_exploit_report(folder)  # an exploitability run (`vistrack exploit`)
        print(f"wrote {page} (exploitability of {exploit_report.read_result(folder)['pursuer']})", file=sys.stderr)
        return 0

    if args.workers is not None and args.workers < 0:
        raise InputError(f"--workers must be >= 0, got {args.workers}")
    config_dir = None
    if args.config is not None:
        if not Path(args.config).is_file():
            raise InputError(f"config file {args.config!r} does not exist")
        config_dir = Path(args.config).parent
    rep = write_report(args.run_dir, gifs=args.gifs, matchup_gifs=args.matchup_gifs, workers=args.workers,
                       progress=args.progress, config_dir=config_dir)
    missing = sum(rep.run.missing().values())
    status = f"{len(rep.run.rows)} of {count(rep.run.total, 'episode')}" + (f", {missing} missing" if missing else "")
    print(f"wrote {rep.page} ({status}; {count(len(rep.gifs), 'GIF')}, {count(len(rep.heatmaps), 'heatmap')})",
          file=sys.stderr)
    return 0
