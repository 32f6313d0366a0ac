"""Every output of a tournament run folder, built from its results alone.

Files written into the run folder (``vistrack tournament`` writes them after playing,
``vistrack report RUN_DIR`` rebuilds them from ``config.json`` and ``results.jsonl``):

* ``report.html``: the whole report as one page (`tournament_page`): config and hash,
  leaderboards with error bars, a heatmap per map (embedded), the ratio to T* on corner
  maps, every matchup with its episodes; sortable tables, a map filter; no network, no server;
* ``rows/<i>-<map>.html``: the rows of each map, linked from the page (`tournament_episodes`);
* ``gifs/``: the episode GIFs the page shows (`tournament_gifs`; cached between rebuilds);
* ``leaderboard.md`` / ``leaderboard.csv`` and ``heatmap_<map>.png`` (`vistrack.baselines.tournament.leaderboard`);
* ``report_settings.json``: the report's own settings (GIF counts, the config's folder),
  so that a plain ``vistrack report RUN_DIR`` rebuilds the same page.

Writers take turns: a report being written holds ``.report.lock`` (a second writer, e.g. a
`vistrack report` while a tournament writes its own at its end, waits for it), and every page
and index is written whole through a uniquely named temporary file (`vistrack.envs.atomic`).

The page depends only on the set of rows (not on their order in the file) and the
settings: a resumed or merged run gets the same bytes. A run still missing episodes is
reported as far as it goes, with the count of the missing ones on top.
"""

from __future__ import annotations

import contextlib
import json
import os
import sys
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from vistrack.baselines.figures import tournament_plots as figures
from vistrack.baselines.reports import html_page, tournament_episodes, tournament_gifs, tournament_page
from vistrack.baselines.reports.text import count
from vistrack.baselines.reports.tournament_run import TournamentRun, load_run
from vistrack.baselines.tournament import leaderboard
from vistrack.baselines.tournament.schema import RawTournament
from vistrack.baselines.tournament.tournament_config import TournamentConfig
from vistrack.envs.errors import InputError

PAGE = "report.html"
SETTINGS = "report_settings.json"
REPORT_LOCK = ".report.lock"
DEFAULT_GIFS = int(RawTournament.model_fields["gifs"].default)
DEFAULT_MATCHUP_GIFS = 1


@dataclass
class Report:
    """Paths written by `write_report`, and the run they describe."""

    page: Path
    leaderboard_md: Path
    leaderboard_csv: Path
    run: TournamentRun
    heatmaps: list[Path] = field(default_factory=list)
    gifs: list[Path] = field(default_factory=list)
    rows_pages: list[Path] = field(default_factory=list)
    team_leaderboard: Path | None = None  # team_leaderboard.md, when the config has team settings


def _settings(out: Path, config: TournamentConfig | None, gifs: int | None, matchup_gifs: int | None,
              config_dir: str | os.PathLike[str] | None) -> dict[str, Any]:
    """Explicit arguments, else the config's, else the last report's (report_settings.json), else defaults."""
    try:
        old = json.loads((out / SETTINGS).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        old = {}
    old = old if isinstance(old, dict) else {}
    if config_dir is None and config is not None and config.source != "<default>" and Path(config.source).is_file():
        config_dir = Path(config.source).parent
    config_dir = str(Path(config_dir).resolve()) if config_dir is not None else old.get("config_dir")
    for name, value in (("gifs", gifs), ("matchup_gifs", matchup_gifs)):
        if value is not None and value < 0:
            raise InputError(f"--{name.replace('_', '-')} must be >= 0, got {value}")
    return {"gifs": gifs if gifs is not None else config.gifs if config is not None
            else int(old.get("gifs", DEFAULT_GIFS)),
            "matchup_gifs": matchup_gifs if matchup_gifs is not None
            else int(old.get("matchup_gifs", DEFAULT_MATCHUP_GIFS)),
            "config_dir": config_dir}


def _heatmap_names(run: TournamentRun) -> dict[str, str]:
    """Map label -> heatmap file name (heatmap_<slug>.png; with the map's index where slugs collide)."""
    slugs = [tournament_gifs.slug(m.label) for m in run.config.maps]
    return {m.label: f"heatmap_{s}.png" if slugs.count(s) == 1 else f"heatmap_{i}-{s}.png"
            for i, (m, s) in enumerate(zip(run.config.maps, slugs, strict=True))}


def _write_heatmaps(run: TournamentRun, stats: list[leaderboard.MatchupStats]) -> dict[str, Path]:
    cfg = run.config
    played = {(s.map, s.pursuer, s.evader) for s in stats}
    out = {}
    for m in cfg.maps:
        if not any(s.map == m.label for s in stats):
            continue
        pending = {(p, e) for p, e in cfg.matchups(m) if (m.label, p, e) not in played}
        path = run.out / _heatmap_names(run)[m.label]
        figures.heatmap(stats, m.label, path, pursuers=[p.name for p in cfg.pursuers],
                        evaders=[e.name for e in cfg.evaders], horizon=cfg.horizon, pending=pending)
        out[m.label] = path
    return out


def _embedded_heatmap(label: str, path: Path) -> html_page.Image:
    from PIL import Image

    with Image.open(path) as im:
        w, h = im.size
    return html_page.Image(html_page.Image.embed(path), f"heatmap of map {label}",
                           "Mean tracking time (s) and escape rate of every matchup; grey: not played.", w, h)


def _write_markdown(run: TournamentRun, stats: list[leaderboard.MatchupStats], heatmaps: dict[str, Path],
                    featured: dict[str, list[tournament_gifs.EpisodeGif]], rep: Report) -> None:
    cfg = run.config
    missing = sum(run.missing().values())
    notes = [f"Config hash `{run.config_hash}`; {len(run.rows)} of {count(run.total, 'episode')}"
             + (f" ({missing} missing: an unfinished run)." if missing else "."),
             (f"Seeds {tournament_page.seed_text(cfg.seeds)} (the same start positions for every matchup of a map); "
              f"v_p = {cfg.v_p:g} m/s, v_e = {cfg.v_e:g} m/s, dt = {cfg.dt:g} s, "
              f"horizon {cfg.horizon:g} s ({cfg.max_cycles} steps: a pursuer win)."),
             "95% confidence intervals: Student t over the episodes of a matchup, clipped to [0, horizon].",
             f"The whole report, with every matchup's episodes: [{PAGE}]({PAGE})."]
    md = leaderboard.markdown(stats, notes=notes, maps=[m.label for m in cfg.maps],
                              pursuers=[p.name for p in cfg.pursuers], evaders=[e.name for e in cfg.evaders])
    for m in cfg.maps:
        links = [f"![{m.label} heatmap]({heatmaps[m.label].name})"] if m.label in heatmaps else []
        links += [f"[{leaderboard.short(g.key[0])} vs {leaderboard.short(g.key[1])}, seed {g.key[3]}, "
                  f"median episode]({g.path})" for g in featured.get(m.label, []) if g.matches is not None]
        if links:
            md = md.replace(f"## Map `{m.label}`\n", f"## Map `{m.label}`\n\n" + "  \n".join(links) + "\n", 1)
    md = _team_report(run, notes, md, rep)
    rep.leaderboard_md.write_text(md, encoding="utf-8")


def _team_report(run: TournamentRun, notes: list[str], md: str, rep: Report) -> str:
    """Write team_leaderboard.md/.csv when the config has team settings; `md` with a link to it."""
    teams = [m.label for m in run.config.maps if m.team]
    if not teams:
        return md
    from vistrack.baselines.tournament import team_stats

    stats = team_stats.team_stats(run.rows, run.config.horizon, teams)
    rep.team_leaderboard, _ = team_stats.write(stats, rep.leaderboard_md.parent, notes=notes)
    return md.replace("\n## ", f"\nTeam settings ({', '.join(teams)}): per-evader statistics in "
                      f"[{rep.team_leaderboard.name}]({rep.team_leaderboard.name}).\n\n## ", 1)


def _remove_stale(out: Path, keep: set[Path]) -> None:
    """Heatmaps, rows pages and old-style GIFs (episode_*.gif) of earlier reports not written now."""
    for old in [*out.glob("heatmap_*.png"), *out.glob("episode_*.gif"), *(out / "rows").glob("*.html")]:
        if old not in keep:
            old.unlink()


def write_report(out: str | os.PathLike[str], *, config: TournamentConfig | None = None, gifs: int | None = None,
                 matchup_gifs: int | None = None, workers: int | None = None, progress: bool = False,
                 config_dir: str | os.PathLike[str] | None = None) -> Report:
    """Write every output of a run folder (see the module docstring) from its results alone.

    Args:
        out: the run folder.
        config: the config that played it, if at hand: it locates the config's map and model
            files (for the GIFs) and gives the default `gifs`; the report itself comes from
            config.json and results.jsonl.
        gifs: GIFs per map (the median episodes of its most interesting matchups).
        matchup_gifs: GIFs per matchup (its most telling episodes; 0 = none).
        workers: processes rendering GIFs (default: the config's; 0 = every core).
        progress: show a progress bar while GIFs render.
        config_dir: where the config's relative map and model paths resolve first (default:
            the folder of `config`'s file, else the one the last report recorded).

    Raises:
        ValueError: no results in `out`, results of another config than `config`, a bad setting.
    """
    out = Path(out)
    settings = _settings(out, config, gifs, matchup_gifs, config_dir)
    run = load_run(out, config_dir=settings["config_dir"])
    if config is not None and config.hash != run.config_hash:
        raise InputError(f"{str(out)!r} holds results of config {run.config_hash!r}, not of this config "
                         f"{config.hash!r}")
    with _one_writer(out):
        return _write(out, run, config, settings, workers, progress)


@contextlib.contextmanager
def _one_writer(out: Path) -> Iterator[None]:
    """Report writers of one folder take turns: a second waits for the first (two at once would write
    the same files). The lock is ``DIR/.report.lock`` (`filelock`; it dies with its process)."""
    from filelock import FileLock, Timeout

    lock = FileLock(str(out / REPORT_LOCK))
    try:
        lock.acquire(timeout=0)
    except Timeout:
        print(f"waiting for another process to finish writing the report of {str(out)!r}", file=sys.stderr)
        lock.acquire()
    try:
        yield
    finally:
        lock.release()


def _write(out: Path, run: TournamentRun, config: TournamentConfig | None, settings: dict[str, Any],
           workers: int | None, progress: bool) -> Report:
    cfg = run.config
    stats = leaderboard.matchup_stats(run.rows, horizon=cfg.horizon)
    rep = Report(out / PAGE, out / "leaderboard.md", out / "leaderboard.csv", run)
    leaderboard.write_csv(stats, rep.leaderboard_csv)
    heatmaps = _write_heatmaps(run, stats)
    rep.heatmaps = list(heatmaps.values())
    chosen = tournament_gifs.choose(run, stats, per_map=settings["gifs"], per_matchup=settings["matchup_gifs"])
    n_workers = (config or cfg).n_workers() if workers is None else max(workers, 0) or cfg.n_workers()
    rendered = tournament_gifs.render(run, chosen, workers=n_workers, progress=progress)
    rep.gifs = [out / g.path for g in rendered if g.matches is not None]
    by_key = {g.key: g for g in rendered}
    featured_keys = tournament_gifs.featured(run, stats, settings["gifs"])
    featured = {m: [by_key[k] for k in keys if k in by_key] for m, keys in featured_keys.items()}
    _write_markdown(run, stats, heatmaps, featured, rep)
    embedded = {m: _embedded_heatmap(m, p) for m, p in heatmaps.items()}
    page = tournament_page.build(run, stats, rendered, embedded, featured_keys, _version())
    for rel, rows_page in tournament_episodes.rows_pages(run).items():
        rep.rows_pages.append(html_page.write(rows_page, out / rel))
    html_page.write(page, rep.page)
    _remove_stale(out, {*rep.heatmaps, *rep.rows_pages})
    (out / SETTINGS).write_text(json.dumps(settings, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    return rep


def _version() -> str:
    import importlib.metadata

    try:
        return importlib.metadata.version("vistrack")
    except importlib.metadata.PackageNotFoundError:
        return "unknown"
