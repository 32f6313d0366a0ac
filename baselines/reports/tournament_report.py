"""Turn a results folder into its leaderboard (Markdown, CSV), heatmaps and GIFs.

Files written into the output folder:
``leaderboard.md``, ``leaderboard.csv``, ``heatmap_<map>.png`` per map and
``episode_<map>_<pursuer>_vs_<evader>.gif`` for the most interesting matchups of each
map (see `vistrack.baselines.figures.tournament_plots`). Only rows of the config's own hash
are ever read (the store refuses others), and the leaderboard is computed from the rows
alone, so it can be rebuilt from results.jsonl at any time.
"""

from __future__ import annotations

import dataclasses
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from vistrack.baselines.figures import tournament_plots as figures
from vistrack.baselines.tournament import leaderboard
from vistrack.baselines.tournament.store import RESULTS, read_rows
from vistrack.baselines.tournament.tournament_config import TournamentConfig


@dataclass
class Report:
    """Paths written by `write_report`."""

    leaderboard_md: Path
    leaderboard_csv: Path
    heatmaps: list[Path] = field(default_factory=list)
    gifs: list[Path] = field(default_factory=list)
    team_leaderboard: Path | None = None  # team_leaderboard.md, when the config has team settings


def _slug(name: str) -> str:
    stem = Path(name).stem if name.endswith(".zip") else name
    return re.sub(r"[^A-Za-z0-9_.-]+", "-", stem).strip("-") or "x"


GifJob = tuple[dict[str, Any], dict[str, Any], dict[str, str], str, str]
"""(row, env kwargs, line-up, path, caption)."""


def _gif_job(job: GifJob) -> int:
    row, env_kwargs, lineup, path, caption = job
    return figures.write_gif(figures.render_episode(row, env_kwargs, lineup=lineup), path, caption=caption)


def _run_gif_jobs(jobs: list[GifJob], workers: int) -> None:
    if workers <= 1 or len(jobs) <= 1:
        for job in jobs:
            _gif_job(job)
        return
    from vistrack.baselines.tournament.workers import pool_context

    with pool_context().Pool(min(workers, len(jobs))) as pool:
        pool.map(_gif_job, jobs, chunksize=1)


def write_report(cfg: TournamentConfig, out: str | os.PathLike[str], *, gifs: int | None = None,
                 heatmaps: bool = True, workers: int | None = None) -> Report:
    """Write the leaderboard, heatmaps and GIFs (stale ones of earlier reports are removed).

    Args:
        cfg: the config whose rows (by hash) are reported.
        out: the results folder.
        gifs: GIFs per map (default: the config's).
        heatmaps: write the heatmap PNGs.
        workers: processes rendering GIFs (default: the config's; 0 = every core).
    """
    out = Path(out)
    rows = [r for r in read_rows(out / RESULTS) if r.get("config_hash") == cfg.hash]
    if not rows:
        raise ValueError(f"{str(out / RESULTS)!r} has no results of config {cfg.hash!r} to report")
    stats = leaderboard.matchup_stats(rows, horizon=cfg.horizon)
    pursuers = [p.name for p in cfg.pursuers]
    evaders = [e.name for e in cfg.evaders]
    maps = [m.label for m in cfg.maps]
    rep = Report(out / "leaderboard.md", out / "leaderboard.csv")
    leaderboard.write_csv(stats, rep.leaderboard_csv)
    k = cfg.gifs if gifs is None else gifs
    for old in [*out.glob("heatmap_*.png"), *out.glob("episode_*.gif")]:
        old.unlink()
    jobs: list[GifJob] = []
    sources = cfg.sources()
    extra: dict[str, list[str]] = {m: [] for m in maps}
    for m in cfg.maps:
        if not any(s.map == m.label for s in stats):
            continue
        if heatmaps:
            path = out / f"heatmap_{_slug(m.label)}.png"
            figures.heatmap(stats, m.label, path, pursuers=pursuers, evaders=evaders, horizon=cfg.horizon)
            rep.heatmaps.append(path)
            extra[m.label].append(f"![{m.label} heatmap]({path.name})")
        if k:
            from vistrack.baselines.tournament.runner import map_env_kwargs

            env_kwargs = map_env_kwargs(cfg, m)
            for s in figures.interesting(stats, m.label, k):
                row = figures.median_row(rows, s)
                path = out / f"episode_{_slug(m.label)}_{_slug(s.pursuer)}_vs_{_slug(s.evader)}.gif"
                caption = (f"{m.label}: {leaderboard.short(s.pursuer)} vs {leaderboard.short(s.evader)}, seed {row['seed']}, "
                           f"{row['tracking_time']:.1f} s ({row['winner']} wins)")
                lineup = m.lineup(sources[("pursuer", s.pursuer)], sources[("evader", s.evader)])
                jobs.append((dict(row), env_kwargs, lineup, str(path), caption))
                rep.gifs.append(path)
                extra[m.label].append(f"[{leaderboard.short(s.pursuer)} vs {leaderboard.short(s.evader)}, "
                                      f"seed {row['seed']}, "
                                      f"{row['tracking_time']:.1f} s]({path.name})")
    _run_gif_jobs(jobs, cfg.n_workers() if workers is None else dataclasses.replace(cfg, workers=workers).n_workers())
    seeds = cfg.seeds
    seed_text = (f"{seeds[0]}..{seeds[-1]}" if list(seeds) == list(range(seeds[0], seeds[-1] + 1))
                 else ", ".join(map(str, seeds)))
    notes = [f"Config `{cfg.source}`, hash `{cfg.hash}`; {len(rows)} episodes.",
             (f"Seeds {seed_text} (the same start positions for every matchup of a map); "
              f"v_p = {cfg.v_p:g} m/s, v_e = {cfg.v_e:g} m/s, dt = {cfg.dt:g} s, "
              f"horizon {cfg.horizon:g} s ({cfg.max_cycles} steps: a pursuer win)."),
             "95% confidence intervals: Student t over the episodes of a matchup, clipped to [0, horizon]."]
    md = leaderboard.markdown(stats, notes=notes, maps=maps, pursuers=pursuers, evaders=evaders)
    for label, links in extra.items():
        if links:
            md = md.replace(f"## Map `{label}`\n", f"## Map `{label}`\n\n" + "  \n".join(links) + "\n", 1)
    md = _team_report(cfg, rows, out, notes, md, rep)
    rep.leaderboard_md.write_text(md, encoding="utf-8")
    return rep


def _team_report(cfg: TournamentConfig, rows: list[dict[str, Any]], out: Path, notes: list[str], md: str,
                 rep: Report) -> str:
    """Write team_leaderboard.md/.csv when the config has team settings; `md` with a link to it."""
    teams = [m.label for m in cfg.maps if m.team]
    if not teams:
        return md
    from vistrack.baselines.tournament import team_stats

    rep.team_leaderboard, _ = team_stats.write(team_stats.team_stats(rows, cfg.horizon, teams), out, notes=notes)
    return md.replace("\n## ", f"\nTeam settings ({', '.join(teams)}): per-evader statistics in "
                      f"[{rep.team_leaderboard.name}]({rep.team_leaderboard.name}).\n\n## ", 1)
