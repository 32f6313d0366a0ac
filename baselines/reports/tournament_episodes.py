"""Matchups and their episodes: the report's matchup table and the rows pages.

* The matchup table: every planned matchup of every map, one row each (episodes played of
  those planned, mean tracking time with its 95% interval as an error bar, escape rate,
  ratio to T* on corner maps). A row opens its episodes: their tracking times as dots
  (coloured by the winner, each a link to its row), the GIFs of its most telling episodes
  (`tournament_gifs`), and a table of the episodes (up to `MAX_LISTED`, shortest first)
  with links to their rows (not their line numbers, which depend on the order in which the
  rows were written: a resumed run gets the same page as an uninterrupted one).
* The rows pages, ``rows/<i>-<map>.html``: every row of one map as results.jsonl holds it,
  in file order, each labelled with its line number.

Anchors: a matchup in report.html is ``#m<i>-p<j>-e<k>``, an episode in its map's rows page
``#p<j>-e<k>-s<seed>``, with i, j, k the indices of map, pursuer and evader in the config
(unique even where two names look alike).
"""

from __future__ import annotations

import json
import math
from collections import defaultdict
from collections.abc import Sequence
from typing import Any

from vistrack.baselines.evaluation.stats import wilson
from vistrack.baselines.reports import html_page as h
from vistrack.baselines.reports.text import count
from vistrack.baselines.reports.tournament_gifs import EpisodeGif, slug
from vistrack.baselines.reports.tournament_run import TournamentRun
from vistrack.baselines.tournament.leaderboard import MatchupStats, short
from vistrack.baselines.tournament.store import Key, row_key

MAX_LISTED = 30  # episodes listed per matchup in report.html (all of them are in the rows page)
MAP = "map"


def map_index(run: TournamentRun, label: str) -> int:
    return next(i for i, m in enumerate(run.config.maps) if m.label == label)


def _index(run: TournamentRun, role: str, name: str) -> int:
    lineup = run.config.pursuers if role == "pursuer" else run.config.evaders
    return next(i for i, p in enumerate(lineup) if p.name == name)


def rows_page(run: TournamentRun, label: str) -> str:
    """The rows page of a map, relative to the run folder."""
    return f"rows/{map_index(run, label)}-{slug(label)}.html"


def matchup_id(run: TournamentRun, label: str, pursuer: str, evader: str) -> str:
    return f"m{map_index(run, label)}-p{_index(run, 'pursuer', pursuer)}-e{_index(run, 'evader', evader)}"


def episode_id(run: TournamentRun, key: Key) -> str:
    p, e, _, seed = key
    return f"p{_index(run, 'pursuer', p)}-e{_index(run, 'evader', e)}-s{seed}"


def episode_href(run: TournamentRun, key: Key) -> str:
    return f"{rows_page(run, key[2])}#{episode_id(run, key)}"


def interval(s: MatchupStats, horizon: float) -> h.Interval:
    """The error bar of a matchup's mean tracking time (a bare dot for n = 1)."""
    if math.isnan(s.ci_low):
        return h.Interval(s.mean, s.mean, s.mean, horizon, f"{s.mean:.1f} s (one episode: no interval)")
    return h.Interval(s.mean, s.ci_low, s.ci_high, horizon, f"{s.mean:.1f} s, 95% CI [{s.ci_low:.1f}, {s.ci_high:.1f}]")


def time_cell(s: MatchupStats, horizon: float, note: str = "") -> h.Cell:
    ci = "" if math.isnan(s.ci_low) else f"95% CI [{s.ci_low:.2f}, {s.ci_high:.2f}] s, "
    return h.Cell(f"{s.mean:.1f}", sort=s.mean, interval=interval(s, horizon), note=note,
                  title=f"{ci}{count(s.n, 'episode')}")


def escape_cell(s: MatchupStats) -> h.Cell:
    lo, hi = wilson(round(s.escape_rate * s.n), s.n)
    return h.Cell(f"{s.escape_rate:.0%}", sort=s.escape_rate, title=f"95% Wilson interval [{lo:.0%}, {hi:.0%}]")


def gif_image(g: EpisodeGif, why: str | None = None) -> h.Image:
    """A GIF as shown on the page (loaded only when it comes into view or its row opens)."""
    note = "" if g.matches else (" Replayed with other code than the run's: this replay differs from the "
                                 "recorded episode.")
    why = g.why if why is None else why
    w, ht = g.size or (None, None)
    return h.Image(g.path, f"episode GIF: {g.caption}", f"{why[:1].upper()}{why[1:]}: {g.caption}.{note}",
                   width=w, height=ht, lazy=True, href=g.path)


def _t_star(row: dict[str, Any]) -> h.Cell:
    t = row.get("t_star")
    if t is None:
        return h.Cell("—", sort=None, cls="muted")
    if t == "inf":
        return h.Cell("∞", sort=math.inf, title="the pursuer can track forever")
    return h.Cell(f"{float(t):.2f}", sort=float(t))


def episode_table(run: TournamentRun, mid: str, rows: Sequence[dict[str, Any]]) -> h.Table:
    corner = any(r.get("ratio") is not None for r in rows)
    columns = [h.Column("seed", numeric=True), h.Column("tracking time (s)", numeric=True), h.Column("winner")]
    if corner:
        columns += [h.Column("T* (s)", numeric=True), h.Column("ratio", numeric=True)]
    columns += [h.Column("LOS broke at (m)", sortable=False),
                h.Column("results.jsonl", sortable=False, title="the episode's row, with its line number")]
    body = []
    for r in sorted(rows, key=lambda r: (float(r["tracking_time"]), int(r["seed"])))[:MAX_LISTED]:
        key = row_key(r)
        cells = [h.Cell(str(r["seed"]), sort=int(r["seed"])),
                 h.Cell(f"{float(r['tracking_time']):.2f}", sort=float(r["tracking_time"])),
                 h.Cell(str(r["winner"]), cls=str(r["winner"]))]
        if corner:
            ratio = r.get("ratio")
            cells += [_t_star(r), h.Cell("—" if ratio is None else f"{float(ratio):.3f}", sort=ratio)]
        broke = r.get("broke_at")
        cells += [h.Cell("—" if broke is None else f"({broke[0]:.2f}, {broke[1]:.2f})", cls="" if broke else "muted"),
                  h.Cell("row", href=episode_href(run, key))]  # its line is on the rows page: the page
                                                                # itself must not depend on the file's order
        body.append(h.Row(cells))
    more = len(rows) - len(body)
    note = f"{more} more episodes in the rows page." if more > 0 else ""
    return h.Table(f"eps-{mid}", columns, body, note=note)


def matchup_details(run: TournamentRun, s: MatchupStats | None, rows: Sequence[dict[str, Any]],
                    gifs: Sequence[EpisodeGif], mid: str) -> list[h.Block]:
    if not rows:
        return [h.Notice("No episode of this matchup has been played yet.", "warning")]
    horizon = run.config.horizon
    dots = [h.Dot(float(r["tracking_time"]), str(r["winner"]),
                  f"seed {r['seed']}: {float(r['tracking_time']):.2f} s, {r['winner']} wins",
                  episode_href(run, row_key(r))) for r in rows]
    blocks: list[h.Block] = [h.Dots(dots, horizon, "s", None if s is None else interval(s, horizon),
                                    legend=[("evader", "evader wins"), ("pursuer", "pursuer wins")],
                                    caption="Tracking time of each episode (a dot links to its row); band: the "
                                            "mean's 95% interval.")]
    shown = [gif_image(g) for g in gifs if g.matches is not None]
    if shown:
        blocks.append(h.Gallery(shown))
    blocks += [h.Notice(f"GIF of seed {g.key[3]} not rendered: {g.problem}.") for g in gifs if g.problem]
    blocks.append(episode_table(run, mid, rows))
    return blocks


def _ratio_cells(s: MatchupStats | None) -> list[h.Cell]:
    muted = h.Cell("—", sort=None, cls="muted")
    if s is None or s.min_ratio is None:
        return [muted, muted, muted]
    mean = muted if s.mean_ratio is None else h.Cell(f"{s.mean_ratio:.2f}", sort=s.mean_ratio)
    return [mean, h.Cell(f"{s.min_ratio:.2f}", sort=s.min_ratio), h.Cell(str(s.censored), sort=s.censored)]


def matchups_section(run: TournamentRun, stats: Sequence[MatchupStats], gifs: Sequence[EpisodeGif]) -> h.Section:
    """Every planned matchup, one sortable row each that opens its episodes."""
    cfg = run.config
    by_stats = {(s.map, s.pursuer, s.evader): s for s in stats}
    rows_of: dict[tuple[str, str, str], list[dict[str, Any]]] = defaultdict(list)
    for r in run.rows:
        rows_of[(r["map"], r["pursuer"], r["evader"])].append(r)
    gifs_of: dict[tuple[str, str, str], list[EpisodeGif]] = defaultdict(list)
    for g in gifs:
        gifs_of[(g.key[2], g.key[0], g.key[1])].append(g)
    columns = [h.Column("map"), h.Column("pursuer"), h.Column("evader"),
               h.Column("episodes", numeric=True, title="played (of those planned)"),
               h.Column("tracking time (s)", numeric=True, title="mean, with its 95% interval"),
               h.Column("escape rate", numeric=True),
               h.Column("mean ratio to T*", numeric=True,
                        title="escape time / min(T*, horizon), mean over the episodes the evader escaped"),
               h.Column("min ratio to T*", numeric=True, title="over all episodes"),
               h.Column("held to horizon", numeric=True,
                        title="episodes the pursuer held to the horizon: censored, left out of the mean ratio")]
    table_rows = []
    for m in cfg.maps:
        for p, e in cfg.matchups(m):
            k = (m.label, p, e)
            s, rows = by_stats.get(k), rows_of.get(k, [])
            mid = matchup_id(run, *k)
            n = f"{len(rows)}" if len(rows) == len(cfg.seeds) else f"{len(rows)} / {len(cfg.seeds)}"
            cells = [h.Cell(m.label, code=True), h.Cell(short(p), code=True), h.Cell(short(e), code=True),
                     h.Cell(n, sort=len(rows), cls="" if len(rows) == len(cfg.seeds) else "warn")]
            if s is None:
                cells += [h.Cell("—", sort=None, cls="muted"), h.Cell("—", sort=None, cls="muted")]
            else:
                cells += [time_cell(s, cfg.horizon), escape_cell(s)]
            cells += _ratio_cells(s)
            table_rows.append(h.Row(cells, facets={MAP: m.label}, id=mid,
                                    details=matchup_details(run, s, rows, gifs_of.get(k, []), mid)))
    return h.Section("Matchups", "matchups", [h.Table("matchup-table", columns, table_rows)],
                     intro="Every matchup of every map: click a column to sort, a row to open its episodes "
                           "(tracking times, GIFs of the most telling ones, links to their rows in results.jsonl).")


def rows_pages(run: TournamentRun) -> dict[str, h.Page]:
    """Rows page path (relative to the run folder) -> its page: a map's rows in file order."""
    pages = {}
    for m in run.config.maps:
        mine = sorted((r for r in run.rows if r["map"] == m.label),
                      key=lambda r: run.lines[row_key(r)])
        items = []
        for r in mine:
            key = row_key(r)
            items.append(h.Record(episode_id(run, key), f"line {run.lines[key]}",
                                  json.dumps(r, allow_nan=False, separators=(",", ":")),
                                  h.Link("matchup", f"../report.html#{matchup_id(run, m.label, key[0], key[1])}")))
        pages[rows_page(run, m.label)] = h.Page(
            f"results.jsonl: map `{m.label}`", [h.Section(count(len(items), "row"), "rows", [
                h.Paragraph("Every row of this map as results.jsonl holds it, in file order, labelled with its "
                            "line number; `matchup` goes back to the matchup in the report."),
                h.Definitions([("report", h.Link("report.html", "../report.html")),
                               ("results file", h.Link("results.jsonl", "../results.jsonl"))]),
                h.Records(items)])],
            subtitle=f"tournament `{run.config_hash}`", toc=False)
    return pages
