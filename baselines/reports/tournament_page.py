"""The tournament's report.html as `html_page` data: run, leaderboards, maps, matchups.

Sections, in reading order (every map-specific element is tagged with the "map" facet, so
the page's map filter hides it):

* Run: how many episodes are in (and which are missing), the config and its hash, the files.
* Pursuers / Evaders: the summary rankings of `leaderboard.summary_rankings` (per map the
  pursuer's worst case over evaders, the evader's best case over pursuers, with the 95%
  Student-t interval of the mean tracking time drawn as an error bar; the mean over maps).
* One section per map: the heatmap, the featured GIFs, the ratio to T* (corner maps), the
  map's rankings.
* Matchups: every matchup of every map in one sortable table; a row opens its episodes
  (`tournament_episodes`).

Everything comes from a `TournamentRun` (the folder alone) and is listed in a fixed order
(config order for maps and policies, key order for rows), so the same rows give the same page.
"""

from __future__ import annotations

import json
from collections import Counter
from collections.abc import Mapping, Sequence
from typing import Any

from vistrack.baselines.reports import html_page as h
from vistrack.baselines.reports import tournament_episodes as episodes
from vistrack.baselines.reports.text import count
from vistrack.baselines.reports.tournament_episodes import escape_cell, time_cell
from vistrack.baselines.reports.tournament_gifs import EpisodeGif
from vistrack.baselines.reports.tournament_run import TournamentRun
from vistrack.baselines.tournament import leaderboard
from vistrack.baselines.tournament.leaderboard import MatchupStats, short
from vistrack.baselines.tournament.store import CONFIG, RESULTS, Key

MAP = "map"  # the facet name


def seed_text(seeds: Sequence[int]) -> str:
    if list(seeds) == list(range(seeds[0], seeds[-1] + 1)):
        return f"{seeds[0]}..{seeds[-1]}"
    return ", ".join(map(str, seeds))


def status_notices(run: TournamentRun, gifs: Sequence[EpisodeGif]) -> list[h.Notice]:
    """What the reader must know first: missing episodes, ignored rows, GIFs that could not be drawn."""
    out = []
    missing = run.missing()
    if missing:
        per_map = ", ".join(f"`{m.label}` {missing[m.label]}" for m in run.config.maps if missing[m.label])
        out.append(h.Notice(
            f"Incomplete run: {len(run.rows)} of {count(run.total, 'episode')}, {sum(missing.values())} missing "
            f"({per_map}). Everything below uses the episodes played so far; run the same "
            f"`vistrack tournament` command again to finish (it resumes), then `vistrack report` to rebuild "
            f"this page.", "warning"))
    if run.duplicates or run.foreign:
        out.append(h.Notice(f"results.jsonl repeats {run.duplicates} episode(s) and holds {run.foreign} row(s) of "
                            f"another config; only the first row of each episode of this config counts.", "warning"))
    problems = Counter(g.problem for g in gifs if g.problem)
    for why, n in sorted(problems.items()):
        out.append(h.Notice(f"{n} GIF(s) not drawn: {why}; rebuild with `vistrack report RUN_DIR --config CONFIG` "
                            "to find it.", "info"))
    replays = sum(g.matches is False for g in gifs)
    if replays:
        out.append(h.Notice(f"{replays} GIF(s) replay an episode differently from its row: the code changed since "
                            "the run (the config hash covers it); their captions say so.", "warning"))
    return out


def run_section(run: TournamentRun, version: str) -> h.Section:
    cfg, ident = run.config, run.identity
    restricted = {p.name: p.maps for p in (*cfg.pursuers, *cfg.evaders) if p.maps}

    def names(items: Sequence[Any]) -> str:
        return ", ".join(f"`{short(p.name)}`" + (f" (maps {', '.join(restricted[p.name])})"
                                                 if p.name in restricted else "") for p in items)

    maps = ", ".join(f"`{m.label}`" + (f" ({m.name}" if m.name != m.label else " (") +
                     "".join(f", {k}={v}" for k, v in sorted(m.params.items())) + f", starts {m.starts})"
                     for m in cfg.maps).replace("(, ", "(")
    game = cfg.game
    files = [h.Link(RESULTS, RESULTS), h.Link(CONFIG, CONFIG), h.Link("leaderboard.md", "leaderboard.md"),
             h.Link("leaderboard.csv", "leaderboard.csv")]
    items: list[tuple[str, str | h.Link | Sequence[h.Link]]] = [
        ("config hash", f"`{run.config_hash}`"),
        ("episodes", f"{len(run.rows)} of {run.total}: {len(cfg.seeds)} per matchup, seeds {seed_text(cfg.seeds)} "
                     "(the same start positions for every matchup of a map)"),
        ("game", f"v_p = {game.v_p:g} m/s, v_e = {game.v_e:g} m/s, dt = {game.dt:g} s, radius {game.radius:g} m, "
                 f"horizon {game.horizon:g} s ({game.max_cycles} steps; reaching it is a pursuer win)"),
        ("maps", maps), ("pursuers", names(cfg.pursuers)), ("evaders", names(cfg.evaders)),
        ("code", f"vistrack {ident.get('version', '?')}; digests "
                 + ", ".join(f"{k} `{v}`" for k, v in sorted(ident.get("code", {}).items()))),
        ("files", files + [h.Link(f"rows of {m.label}", episodes.rows_page(run, m.label)) for m in cfg.maps]),
    ]
    text = json.dumps({"config_hash": run.config_hash, "config": ident}, indent=1, sort_keys=True)
    return h.Section("Run", "run", [
        h.Definitions(items), h.Code(text, summary="The config as recorded in config.json (what the hash covers)"),
        h.Paragraph("Tracking time: how long the pursuer kept line of sight (s); an episode reaching the horizon "
                    "is a pursuer win. Intervals: two-sided 95% Student t over the episodes of a matchup, "
                    "clipped to [0, horizon]; escape rate: the fraction of episodes the evader broke line of "
                    "sight. Pursuers rank by their worst case over evaders (the quantity the optimal pursuer "
                    "maximises), evaders by their best case over pursuers."),
    ])


def summary_section(run: TournamentRun, stats: Sequence[MatchupStats], role: str) -> h.Section:
    """The summary ranking of one role, a column per map (each with its error bar)."""
    maps = [m.label for m in run.config.maps]
    horizon = run.config.horizon
    ranked = leaderboard.summary_rankings(stats, maps, role)
    columns = [h.Column("rank", numeric=True), h.Column(role)]
    columns += [h.Column(m, numeric=True, facets={MAP: m}, title=f"mean tracking time (s) on {m}") for m in maps]
    columns.append(h.Column("mean over maps", numeric=True))
    other_role = "evader" if role == "pursuer" else "pursuer"
    complete = {(s.map, s.pursuer, s.evader) for s in stats if s.n >= len(run.config.seeds)}
    rows = []
    for i, (name, cases, avg) in enumerate(ranked, 1):
        cells = [h.Cell(str(i), sort=i), h.Cell(short(name), code=True)]
        for m in maps:
            s = cases.get(m)
            if s is None:
                cells.append(h.Cell("—", sort=None, cls="muted"))
                continue
            other = short(s.evader if role == "pursuer" else s.pursuer)
            note = f"vs `{other}`, {s.escape_rate:.0%}\u00a0esc."
            tmap = next(x for x in run.config.maps if x.label == m)
            planned = [mu for mu in run.config.matchups(tmap) if mu[0 if role == "pursuer" else 1] == name]
            done = sum((m, p, e) in complete for p, e in planned)
            if done < len(planned):  # an unfinished run: a worst (best) case over part of the opponents
                note += f"; {done} of {len(planned)} {other_role}s done"
            cells.append(time_cell(s, horizon, note))
        cells.append(h.Cell("—" if avg is None else f"{avg:.1f}", sort=avg))
        rows.append(h.Row(cells))
    what = "worst case over evaders (highest first)" if role == "pursuer" else "best case over pursuers (lowest first)"
    return h.Section(f"{role.capitalize()}s", f"{role}s", [h.Table(f"summary-{role}s", columns, rows)],
                     intro=f"{role.capitalize()}s by their {what}: per map the mean tracking time (s) of that "
                           "matchup with its 95% interval, the opponent and the escape rate there"
                           + (f" (and, the run being unfinished, how many of its {other_role}s are done)"
                              if run.missing() else "")
                           + "; the mean over maps counts policies that play every map.")


def ratio_table(run: TournamentRun, stats: Sequence[MatchupStats], label: str) -> h.Table | None:
    """Pursuer x evader mean (min) ratio of tracking time to min(T*, horizon) on a corner map."""
    ms = {(s.pursuer, s.evader): s for s in stats if s.map == label and s.min_ratio is not None}
    if not ms:
        return None
    cfg = run.config
    evs = [e.name for e in cfg.evaders if any(k[1] == e.name for k in ms)]
    columns = [h.Column("pursuer \\ evader")] + [h.Column(short(e), numeric=True) for e in evs]
    rows = []
    for p in (p.name for p in cfg.pursuers if any(k[0] == p.name for k in ms)):
        cells = [h.Cell(short(p), code=True)]
        for e in evs:
            s = ms.get((p, e))
            held = f"; {s.censored} of {s.n} held" if s is not None and s.censored else ""
            cells.append(h.Cell("—", sort=None, cls="muted") if s is None or s.min_ratio is None else
                         h.Cell("—" if s.mean_ratio is None else f"{s.mean_ratio:.2f}", sort=s.mean_ratio,
                                note=f"min {s.min_ratio:.2f}{held}"))
        rows.append(h.Row(cells))
    return h.Table(f"ratio-{episodes.map_index(run, label)}", columns, rows,
                   caption="Ratio of tracking time to min(T*, horizon), T* the corner game's guaranteed tracking "
                           "time from each start (corner solver): mean over the episodes the evader escaped; below, "
                           "the min over all episodes and how many the pursuer held to the horizon (censored: "
                           "their ratio only bounds the escape time from below, so they are left out of the mean; "
                           "— where the evader never escaped). 1 is what the optimal pursuer guarantees.")


def ranking_table(run: TournamentRun, stats: Sequence[MatchupStats], label: str, role: str) -> h.Table:
    rank = leaderboard.rank_pursuers if role == "pursuer" else leaderboard.rank_evaders
    other = "evader" if role == "pursuer" else "pursuer"
    case = "worst-case" if role == "pursuer" else "best-case"
    columns = [h.Column("rank", numeric=True), h.Column(role), h.Column(f"{case} {other}"),
               h.Column("tracking time (s)", numeric=True), h.Column("escape rate", numeric=True)]
    rows = [h.Row([h.Cell(str(i), sort=i), h.Cell(short(getattr(s, role)), code=True),
                   h.Cell(short(getattr(s, other)), code=True), time_cell(s, run.config.horizon), escape_cell(s)])
            for i, s in enumerate(rank(stats, label), 1)]
    return h.Table(f"rank-{episodes.map_index(run, label)}-{role}s", columns, rows,
                   caption=f"{role.capitalize()}s by {case} ({'highest' if role == 'pursuer' else 'lowest'} "
                           "tracking time first)")


def map_section(run: TournamentRun, stats: Sequence[MatchupStats], label: str, heatmap: h.Image | None,
                featured: Sequence[EpisodeGif]) -> h.Section:
    figures: list[h.Block] = []
    if heatmap is not None:
        figures.append(heatmap)
    figures += [episodes.gif_image(g, "median episode") for g in featured if g.matches is not None]
    blocks: list[h.Block] = [h.Columns(figures)] if figures else []
    if len(figures) > (heatmap is not None):
        blocks.append(h.Paragraph("GIFs: the median episode of the champions' matchup (best pursuer against best "
                                  "evader) and of the most contested ones (escape rate nearest 50%)."))
    table = ratio_table(run, stats, label)
    if table is not None:
        blocks.append(table)
    blocks.append(h.Columns([ranking_table(run, stats, label, "pursuer"), ranking_table(run, stats, label, "evader")]))
    m = next(x for x in run.config.maps if x.label == label)
    n = len(run.config.matchups(m)) * len(run.config.seeds)
    have = sum(1 for r in run.rows if r["map"] == label)
    return h.Section(f"Map `{label}`", f"map-{episodes.map_index(run, label)}", blocks, facets={MAP: label},
                     intro=f"{have} of {count(n, 'episode')}.")


def build(run: TournamentRun, stats: Sequence[MatchupStats], gifs: Sequence[EpisodeGif],
          heatmaps: Mapping[str, h.Image], featured: Mapping[str, Sequence[Key]], version: str) -> h.Page:
    """The whole report.html.

    Args:
        run: the run folder read back.
        stats: `leaderboard.matchup_stats` of its rows.
        gifs: every rendered (or attempted) episode GIF.
        heatmaps: map label -> its heatmap (embedded).
        featured: map label -> keys of its featured GIFs.
        version: the package version (footer).
    """
    by_key = {g.key: g for g in gifs}
    labels = [m.label for m in run.config.maps]
    sections = [run_section(run, version), summary_section(run, stats, "pursuer"),
                summary_section(run, stats, "evader")]
    sections += [map_section(run, stats, m, heatmaps.get(m), [by_key[k] for k in featured.get(m, ()) if k in by_key])
                 for m in labels]
    sections.append(episodes.matchups_section(run, stats, gifs))
    done = "" if not run.missing() else f" (incomplete: {len(run.rows)} of {count(run.total, 'episode')})"
    return h.Page(
        f"Tournament `{run.config_hash}`", sections,
        subtitle=f"{count(len(run.config.pursuers), 'pursuer')} × {count(len(run.config.evaders), 'evader')} × "
                 f"{count(len(labels), 'map')} × {count(len(run.config.seeds), 'episode')}{done}",
        facets=[h.Facet(MAP, "maps", labels)], notices=status_notices(run, gifs),
        footer=f"Built by vistrack {version} from `{RESULTS}` and `{CONFIG}` alone: `vistrack report RUN_DIR` "
               "rebuilds this page.")
