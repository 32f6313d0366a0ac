"""`vistrack tournament`: every pursuer x evader x map x N seeded episodes, leaderboard and figures."""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import tyro

from vistrack.baselines.reports.text import count
from vistrack.envs.errors import InputError, check_out_dir

HELP = ("play a tournament (default: the main job: built-in maps, analytic, field, scripted and "
        "learned policies) and write its report (report.html, leaderboard, heatmaps, GIFs)")


def _schema() -> str:
    """The config file's keys with their defaults, for --help (from the pydantic schema)."""
    from vistrack.baselines.tournament.schema import DEFAULT_EPISODES, RawTournament
    from vistrack.envs.params import GAME_FIELDS, GameParams

    game = GameParams()
    keys = [f"{k} = {DEFAULT_EPISODES if k == 'episodes' else f.default!r}"
            for k, f in RawTournament.model_fields.items() if k not in ("game", "policies", "maps")]
    keys += [f"{k} = {getattr(game, k)!r}" for k in GAME_FIELDS]
    return ("CONFIG keys (TOML; see vistrack.baselines.tournament.tournament_config): " + ", ".join(keys)
            + ", [policies] learned/pursuers/evaders, [[maps]] name/label/starts/map parameters")


@dataclass(frozen=True)
class Args:
    """Play every pursuer x evader x map x N seeded episodes; write report.html, the leaderboard, heatmaps and GIFs."""

    config: tyro.conf.Positional[str | None] = None
    """TOML config file (default: the built-in default job, vistrack/baselines/tournament/default.toml)"""
    out: str = "runs/tournament"
    """output folder: results.jsonl, report.html, leaderboard.md/.csv, PNGs, GIFs (an interrupted run resumes here)"""
    workers: int | None = None
    """worker processes (default: the config's; 0 = every core)"""
    episodes: int | None = None
    """episodes per matchup per map (overrides the config's episodes/seeds)"""
    gifs: int | None = None
    """GIFs of interesting matchups per map (default: the config's; 0 = none)"""
    matchup_gifs: int | None = None
    """GIFs of each matchup's most telling episodes in report.html (default: the last report's in --out, else 1; 0 = none)"""
    backend: Literal["local", "ray"] = "local"
    """local process pool, or a Ray cluster (RAY_ADDRESS, else a local Ray instance; needs the 'ray' extra)"""
    fresh: bool = False
    """discard the results already in --out, and the last report's settings (needed after a config or code change: results of another config are never mixed)"""
    progress: bool = True
    """show a progress bar"""
    check: bool = False
    """validate the config, print the plan and exit without playing"""
    batch: bool = True
    """play each matchup whose policies all have exact vectorised batched forms as one batch of worlds (the same rows; --no-batch: every episode in the scalar env)"""


DESCRIPTION = _schema
"""Appended to --help by the CLI."""


def run(args: Args) -> int:
    from vistrack.baselines.reports.tournament_report import write_report
    from vistrack.baselines.tournament import tournament_config as tconfig
    from vistrack.baselines.tournament.runner import run_tournament

    if args.workers is not None and args.workers < 0:
        raise InputError(f"--workers must be >= 0, got {args.workers}")
    if args.episodes is not None and args.episodes < 1:
        raise InputError(f"--episodes must be >= 1, got {args.episodes}")
    if args.matchup_gifs is not None and args.matchup_gifs < 0:
        raise InputError(f"--matchup-gifs must be >= 0, got {args.matchup_gifs}")
    check_out_dir(args.out)
    cfg = tconfig.load(args.config, episodes=args.episodes, workers=args.workers, gifs=args.gifs)
    n = sum(len(cfg.matchups(m)) for m in cfg.maps)
    print(f"tournament {cfg.hash}: {count(len(cfg.pursuers), 'pursuer')} x {count(len(cfg.evaders), 'evader')}, "
          f"{count(len(cfg.maps), 'map')} ({count(n, 'matchup')}) x {count(len(cfg.seeds), 'episode')} = "
          f"{count(n * len(cfg.seeds), 'episode')}, {count(cfg.n_workers(), 'worker')} -> {args.out}", file=sys.stderr)
    if args.check:
        for m in cfg.maps:
            print(f"  map {m.label}: {count(len(cfg.matchups(m)), 'matchup')}", file=sys.stderr)
        return 0
    from vistrack.baselines.tournament.ray_backend import ClusterError

    try:
        summary = run_tournament(cfg, args.out, backend=args.backend, progress=args.progress, batch=args.batch,
                                 fresh=args.fresh)
    except (KeyboardInterrupt, ClusterError) as exc:
        from vistrack.baselines.tournament.store import RESULTS, read_rows

        path = Path(args.out) / RESULTS
        done = len(read_rows(path)) if path.exists() else 0
        saved = f"{count(done, 'episode')} {'is' if done == 1 else 'are'} saved in {path}; run the same command to resume"
        shown = f" (`vistrack report {args.out}` shows what is in)" if done else ""
        if isinstance(exc, KeyboardInterrupt):
            print(f"\ninterrupted: {saved}{shown}", file=sys.stderr)
            return 130
        print(f"vistrack tournament: error: {exc}; {saved}", file=sys.stderr)
        return 1
    if args.fresh:  # the last report's settings go with its results
        from vistrack.baselines.reports.tournament_report import SETTINGS

        (Path(args.out) / SETTINGS).unlink(missing_ok=True)
    if summary.resumed:
        print(f"resumed: {count(summary.resumed, 'episode')} {'was' if summary.resumed == 1 else 'were'} already "
              f"done, played {summary.played}",
              file=sys.stderr)
    if summary.played:
        print(f"played {count(summary.played, 'episode')} in {summary.wall_s:.0f} s "
              f"({summary.cpu_s:.0f} CPU s in the workers)", file=sys.stderr)
    rep = write_report(args.out, config=cfg, matchup_gifs=args.matchup_gifs, progress=args.progress)
    print(f"wrote {rep.page} (open it in a browser), {rep.leaderboard_md}, {rep.leaderboard_csv}, "
          f"{count(len(rep.heatmaps), 'heatmap')}, {count(len(rep.gifs), 'GIF')}", file=sys.stderr)
    print(rep.leaderboard_md.read_text().split("\n## Map", 1)[0].rstrip())
    return 0
