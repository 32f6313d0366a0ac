"""Which episodes of a tournament get a GIF, and rendering them (cached) into RUN_DIR/gifs/.

Chosen episodes:

* per matchup, its `per_matchup` most telling episodes (`vistrack.baselines.tournament.telling`):
  the evader's best (the lowest ratio to T* on corner maps, else the shortest tracking time),
  the median (lower median by tracking time), the pursuer's best (the longest), then the rest
  by the first order; ties by seed;
* per map, the median episode of its `per_map` most interesting matchups (the champions'
  matchup and the most contested ones: `vistrack.baselines.figures.tournament_plots.interesting`),
  the GIFs that leaderboard.md links.

A GIF draws its episode as recorded when it was played on the batch
(`vistrack.baselines.tournament.recordings`), else replays its row
(`vistrack.baselines.figures.episode_gif`): either way it depends only on the row, the config
hash (which covers the code) and the drawing style. ``gifs/index.json``
records the hash, the style and, per file, whether its replay ended as the row says; a
report reuses the GIFs it lists when the hash and style are the same, renders the others
in a process pool (recording them in the index as they come, so an interrupted report
resumes), and removes GIFs no longer chosen. File names carry the indices of map,
pursuer and evader in the config (so two names with the same slug never share a file):
``gifs/<i>-<map>/p<j>-<pursuer>_vs_e<k>-<evader>_s<seed>.gif``.
"""

from __future__ import annotations

import json
import re
import sys
from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from vistrack.baselines.figures.tournament_plots import interesting, median_row
from vistrack.baselines.reports.tournament_run import TournamentRun
from vistrack.baselines.tournament.leaderboard import MatchupStats, short
from vistrack.baselines.tournament.store import Key, row_key
from vistrack.baselines.tournament.telling import telling
from vistrack.envs.atomic import atomic_write_text
from vistrack.envs.params import GameParams

GIFS = "gifs"
INDEX = "index.json"
STYLE = {"format": 2, "width": 288, "max_frames": 40, "fps": 12.0}
"""The drawing style (a change re-renders every GIF)."""


@dataclass(frozen=True)
class EpisodeGif:
    """One chosen episode's GIF.

    Attributes:
        key: (pursuer, evader, map, seed).
        path: relative to the run folder (posix).
        why: what makes it telling ("shortest episode", "lowest ratio to T*", "median episode", ...).
        caption: drawn on the GIF and shown under it.
        matches: the replay ended as the row says (None: not rendered, see `problem`).
        problem: why it could not be rendered (a file of the config not found).
    """

    key: Key
    path: str
    why: str
    caption: str
    matches: bool | None = None
    problem: str = ""
    size: tuple[int, int] | None = None  # px, once rendered


def slug(name: str) -> str:
    """A file-name-safe form of a policy or map name (model paths by their stem)."""
    stem = Path(name).stem if name.endswith(".zip") else name
    return re.sub(r"[^A-Za-z0-9_.-]+", "-", stem).strip("-.") or "x"


def gif_path(run: TournamentRun, key: Key) -> str:
    p, e, m, seed = key
    cfg = run.config
    mi = next(i for i, x in enumerate(cfg.maps) if x.label == m)
    pi = next(i for i, x in enumerate(cfg.pursuers) if x.name == p)
    ei = next(i for i, x in enumerate(cfg.evaders) if x.name == e)
    return f"{GIFS}/{mi}-{slug(m)}/p{pi}-{slug(p)}_vs_e{ei}-{slug(e)}_s{seed}.gif"


def caption(row: dict[str, Any]) -> str:
    return (f"{row['map']}: {short(row['pursuer'])} vs {short(row['evader'])}, seed {row['seed']}, "
            f"{float(row['tracking_time']):.1f} s ({row['winner']} wins)")


def choose(run: TournamentRun, stats: Sequence[MatchupStats], *, per_map: int, per_matchup: int) -> list[EpisodeGif]:
    """The episodes that get a GIF (see the module docstring), in key order."""
    groups: dict[tuple[str, str, str], list[dict[str, Any]]] = defaultdict(list)
    for r in run.rows:
        groups[(r["map"], r["pursuer"], r["evader"])].append(r)
    why: dict[Key, list[str]] = defaultdict(list)
    for rows in groups.values():
        for row, reason in telling(rows, per_matchup):
            why[row_key(row)].append(reason)
    for m in run.config.maps:
        for s in interesting(stats, m.label, per_map):
            reasons = why[row_key(dict(median_row(run.rows, s)))]
            if "median episode" not in reasons:
                reasons.append("median episode")
    rows_by_key = {row_key(r): r for r in run.rows}
    return [EpisodeGif(k, gif_path(run, k), " and ".join(why[k]), caption(rows_by_key[k])) for k in sorted(why)]


def featured(run: TournamentRun, stats: Sequence[MatchupStats], per_map: int) -> dict[str, list[Key]]:
    """Map label -> the keys of its featured GIFs (the median episodes of its interesting matchups)."""
    out: dict[str, list[Key]] = {}
    for m in run.config.maps:
        out[m.label] = [row_key(dict(median_row(run.rows, s))) for s in interesting(stats, m.label, per_map)]
    return out


Job = tuple[dict[str, Any], dict[str, Any], dict[str, str], str, str, Any]
"""(row, env kwargs, line-up, output file, caption, the recorded (positions, seen) or None: replay)."""


def _render(job: Job) -> tuple[str, bool, int]:
    from vistrack.baselines.figures import episode_gif

    row, env_kwargs, lineup, path, text, recorded = job
    if recorded is not None:  # drawn from the play itself (`vistrack.baselines.tournament.recordings`)
        positions, seen = recorded
        n = sum(a.startswith("pursuer") for a in lineup)
        rep = episode_gif.Replay(positions, seen, n, float(env_kwargs.get("radius", GameParams().radius)),
                                 int(row["steps"]), str(row["winner"]), True)
    else:
        rep = episode_gif.replay(row, env_kwargs, lineup)
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    episode_gif.write_gif(rep, env_kwargs["map"], path, caption=text, width=int(STYLE["width"]),
                          max_frames=int(STYLE["max_frames"]), fps=float(STYLE["fps"]))
    return path, rep.matches, rep.steps


def _read_index(folder: Path) -> dict[str, Any]:
    try:
        data = json.loads((folder / INDEX).read_text(encoding="utf-8"))
        return data if isinstance(data, dict) else {}
    except (OSError, ValueError):
        return {}


def _jobs(run: TournamentRun, todo: Sequence[EpisodeGif]) -> tuple[list[Job], dict[Key, str]]:
    """Render jobs of `todo`, and the problem of each GIF that cannot be rendered."""
    from vistrack.baselines.tournament import recordings
    from vistrack.baselines.tournament.runner import map_env_kwargs

    cfg = run.config
    sources = cfg.sources()
    rows = {row_key(r): r for r in run.rows}
    env_kwargs: dict[str, dict[str, Any]] = {}
    jobs, problems = [], {}
    for g in todo:
        p, e, m, _ = g.key
        missing = [run.unresolved[k] for k in (("map", next(x.name for x in cfg.maps if x.label == m)),
                                               ("pursuer", p), ("evader", e)) if k in run.unresolved]
        if missing:
            problems[g.key] = "; ".join(missing)
            continue
        spec = next(x for x in cfg.maps if x.label == m)
        if m not in env_kwargs:
            env_kwargs[m] = map_env_kwargs(cfg, spec)
        lineup = spec.lineup(sources[("pursuer", p)], sources[("evader", e)])
        jobs.append((rows[g.key], env_kwargs[m], lineup, str(run.out / g.path), g.caption,
                     recordings.load(run.out, run.config_hash, rows[g.key])))
    return jobs, problems


def render(run: TournamentRun, gifs: Sequence[EpisodeGif], *, workers: int = 1,
           progress: bool = False) -> list[EpisodeGif]:
    """Render the GIFs not already in RUN_DIR/gifs (see the module docstring); returns them with
    `matches` (or `problem`) filled in. Stale GIFs of earlier reports are removed."""
    from tqdm import tqdm

    folder = run.out / GIFS
    index = _read_index(folder)
    same = index.get("config_hash") == run.config_hash and index.get("style") == STYLE
    known: dict[str, Any] = index.get("files", {}) if same else {}
    done = {g.path: bool(known[g.path]["matches"]) for g in gifs
            if g.path in known and (run.out / g.path).is_file()}
    jobs, problems = _jobs(run, [g for g in gifs if g.path not in done])
    with tqdm(total=len(jobs), desc="GIFs", unit="gif", file=sys.stderr, disable=not progress or not jobs,
              dynamic_ncols=True) as bar:
        for path, matches, _ in _map(_render, jobs, workers):
            done[Path(path).relative_to(run.out).as_posix()] = matches
            bar.update(1)
            # resumable: an interrupted report keeps the GIFs drawn so far
            _write_index(folder, run.config_hash, {**known, **{p: {"matches": m} for p, m in done.items()}})
    out = [replace(g, matches=done.get(g.path), problem=problems.get(g.key, ""),
                   size=_size(run.out / g.path) if g.path in done else None) for g in gifs]
    keep = {g.path for g in out if g.matches is not None}
    if folder.is_dir():
        for f in sorted(folder.rglob("*.gif")):
            if f.relative_to(run.out).as_posix() not in keep:
                f.unlink()
        for d in sorted((d for d in folder.rglob("*") if d.is_dir()), reverse=True):
            if not any(d.iterdir()):
                d.rmdir()
    if keep:
        _write_index(folder, run.config_hash, {p: {"matches": done[p]} for p in keep})
    else:
        (folder / INDEX).unlink(missing_ok=True)
    return out


def _write_index(folder: Path, config_hash: str, files: dict[str, Any]) -> None:
    """gifs/index.json (written whole through a temporary file: a reader never sees half of it)."""
    record = {"config_hash": config_hash, "style": STYLE, "files": dict(sorted(files.items()))}
    atomic_write_text(folder / INDEX, json.dumps(record, indent=1, sort_keys=True) + "\n")


def _size(path: Path) -> tuple[int, int]:
    from PIL import Image

    with Image.open(path) as im:
        return (int(im.width), int(im.height))


def _map(fn: Any, jobs: list[Job], workers: int) -> Any:
    """fn over jobs: in-process for one worker, else in a pool of the project's start method."""
    if workers <= 1 or len(jobs) <= 1:
        yield from map(fn, jobs)
        return
    from vistrack.baselines.tournament.workers import pool_context

    with pool_context().Pool(min(workers, len(jobs))) as pool:
        yield from pool.imap_unordered(fn, jobs, chunksize=1)
