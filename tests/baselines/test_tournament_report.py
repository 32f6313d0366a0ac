"""report.html of a tiny tournament: its numbers are the rows', it opens offline, it rebuilds byte for byte
from the results alone (in any row order), and an unfinished run says what is missing."""

from __future__ import annotations

import base64
import json
import math
import os
import re
import shutil
import statistics
from collections import defaultdict

import numpy as np
import pytest

from tests.baselines.report_helpers import TINY, TOTAL, copy_results, parse, tiny_run
from vistrack.baselines.cli.main import main
from vistrack.baselines.reports.tournament_report import write_report
from vistrack.baselines.tournament import tournament_config as tconfig
from vistrack.baselines.tournament.runner import run_tournament
from vistrack.baselines.tournament.store import RESULTS, read_rows


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    cfg = tiny_run(out)
    return cfg, out


def groups(rows):
    g = defaultdict(list)
    for r in rows:
        g[(r["map"], r["pursuer"], r["evader"])].append(r)
    return g


def kids(node, *tags):
    return [c for c in node.children if c.tag in tags]


def bodies(table):
    """A sortable table's row groups (one tbody per row and its details)."""
    return kids(table, "tbody")


def cells(tbody):
    """The cells of a row group's main row."""
    return kids(kids(tbody, "tr")[0], "td", "th")


def test_matchup_rows_are_the_episodes(run):
    cfg, out = run
    doc = parse((out / "report.html").read_text())
    by = groups(read_rows(out / RESULTS))
    maps = [m.label for m in cfg.maps]
    pursuers, evaders = [p.name for p in cfg.pursuers], [e.name for e in cfg.evaders]
    assert len(bodies(doc.find_id("matchup-table"))) == len(by) == 8
    for (m, p, e), rs in by.items():
        body = doc.find_id(f"m{maps.index(m)}-p{pursuers.index(p)}-e{evaders.index(e)}")
        c = cells(body)
        assert [x.all_text().strip() for x in c[:3]] == [m, p, e]
        assert int(c[3].attrs["data-sort"]) == len(rs) == 3
        ts = [r["tracking_time"] for r in rs]
        assert float(c[4].attrs["data-sort"]) == pytest.approx(statistics.fmean(ts))
        assert float(c[5].attrs["data-sort"]) == pytest.approx(sum(r["winner"] == "evader" for r in rs) / 3)
        if m == "corner":  # the mean over escapes only; the episodes held to the horizon counted apart
            escaped = [r["ratio"] for r in rs if r["winner"] == "evader"]
            if escaped:
                assert float(c[6].attrs["data-sort"]) == pytest.approx(statistics.fmean(escaped))
            else:
                assert c[6].attrs["data-sort"] == ""
            assert float(c[7].attrs["data-sort"]) == pytest.approx(min(r["ratio"] for r in rs))
            assert int(c[8].attrs["data-sort"]) == sum(r["winner"] == "pursuer" for r in rs)
        else:
            assert c[6].attrs["data-sort"] == c[7].attrs["data-sort"] == c[8].attrs["data-sort"] == ""
        # its details: one dot per episode at its tracking time, one episode row per episode
        details = kids(body, "tr")[1]
        assert len(list(details.iter("circle"))) == 3
        episodes = [t for t in details.iter("table") if t.attrs.get("id", "").startswith("eps-")][0]
        assert sorted(float(cells(b)[1].attrs["data-sort"]) for b in bodies(episodes)) == sorted(ts)


def test_summary_ranks_by_worst_case(run):
    """Pursuers in order of their worst case over evaders, straight from the rows."""
    cfg, out = run
    doc = parse((out / "report.html").read_text())
    by = groups(read_rows(out / RESULTS))
    for role, order in (("pursuer", -1), ("evader", 1)):  # the worst / best case: the least tracking time
        table = doc.find_id(f"summary-{role}s")
        names = [cells(b)[1].all_text().strip() for b in bodies(table)]
        assert sorted(names) == sorted(p.name for p in getattr(cfg, f"{role}s"))
        for i, m in enumerate(m.label for m in cfg.maps):
            col = [float(cells(b)[2 + i].attrs["data-sort"]) for b in bodies(table)]
            for name, v in zip(names, col, strict=True):
                means = [statistics.fmean(r["tracking_time"] for r in rs) for (mm, p, e), rs in by.items()
                         if mm == m and (p if role == "pursuer" else e) == name]
                assert v == pytest.approx(min(means))
        overall = [float(cells(b)[-1].attrs["data-sort"]) for b in bodies(table)]
        assert overall == sorted(overall, key=lambda x: order * x)


def test_heatmaps_are_embedded_and_intervals_drawn(run):
    cfg, out = run
    html = (out / "report.html").read_text()
    doc = parse(html)
    for m in cfg.maps:
        section = doc.find_id(f"map-{[x.label for x in cfg.maps].index(m.label)}")
        assert section.attrs["data-f-map"] == m.label
        imgs = [i.attrs["src"] for i in section.iter("img") if i.attrs["src"].startswith("data:image/png;base64,")]
        assert [base64.b64decode(s.split(",", 1)[1]) for s in imgs] == [(out / f"heatmap_{m.label}.png").read_bytes()]
    bars = list(doc.find_id("summary-pursuers").iter("svg"))
    assert len(bars) == 2 * len(cfg.maps) and all(b.attrs["class"] == "ci" for b in bars)


def _refs(doc):
    for n in doc.iter():
        for attr in ("href", "src"):
            if attr in n.attrs:
                yield n.attrs[attr]


def test_page_opens_offline_and_every_link_resolves(run):
    _, out = run
    pages = [out / "report.html", *sorted((out / "rows").glob("*.html"))]
    docs = {p: parse(p.read_text()) for p in pages}
    for page, doc in docs.items():
        text = page.read_text()
        assert not re.search(r"""(src|href)=["']?(https?:|//|ftp:)""", text), page
        assert "<link" not in text and not re.search(r"<script[^>]+src=", text)
        for ref in _refs(doc):
            if ref.startswith("data:"):
                continue
            path, _, anchor = ref.partition("#")
            target = (page.parent / path).resolve() if path else page
            assert target.is_file(), (page.name, ref)
            if anchor:
                tdoc = docs.get(target) or parse(target.read_text())
                assert tdoc.find_id(anchor) is not None, (page.name, ref)


def test_rows_pages_are_the_lines_of_the_results_file(run):
    cfg, out = run
    lines = (out / RESULTS).read_text().splitlines()
    seen = 0
    for i, m in enumerate(cfg.maps):
        doc = parse((out / "rows" / f"{i}-{m.label}.html").read_text())
        for li in doc.iter("li"):
            n = int(next(li.iter("a")).all_text().removeprefix("line "))
            text = next(li.iter("code")).all_text()
            assert text == lines[n - 1] and json.loads(text)["map"] == m.label
            seen += 1
    assert seen == len(lines) == TOTAL


def test_rebuild_is_byte_identical_and_reuses_the_gifs(run, capsys):
    _, out = run
    files = sorted(p for p in out.rglob("*") if p.is_file() and p.suffix in (".html", ".gif", ".md", ".csv", ".png"))
    before = {p: (p.read_bytes(), p.stat().st_mtime_ns) for p in files}
    assert main(["report", str(out), "--no-progress"]) == 0
    assert f"{TOTAL} of {TOTAL} episodes" in capsys.readouterr().err
    after = sorted(p for p in out.rglob("*") if p.is_file() and p.suffix in (".html", ".gif", ".md", ".csv", ".png"))
    assert after == files
    for p, (data, mtime) in before.items():
        assert p.read_bytes() == data, p
        if p.suffix == ".gif":
            assert p.stat().st_mtime_ns == mtime, f"{p} was rendered again"


def test_same_rows_in_another_order_give_the_same_page(run, tmp_path):
    """As a resumed or merged run writes them: the rows reversed; GIFs rendered afresh, same bytes."""
    _, out = run
    lines = (out / RESULTS).read_text().splitlines()
    other = copy_results(out, tmp_path / "other", lines[::-1])
    write_report(other, workers=1)
    assert (other / "report.html").read_bytes() == (out / "report.html").read_bytes()
    gifs = sorted(p.relative_to(out) for p in (out / "gifs").rglob("*.gif"))
    assert gifs and gifs == sorted(p.relative_to(other) for p in (other / "gifs").rglob("*.gif"))
    assert all((other / g).read_bytes() == (out / g).read_bytes() for g in gifs)
    doc = parse((other / "rows" / "0-corner.html").read_text())  # the rows page follows the file
    labels = [int(next(li.iter("a")).all_text().removeprefix("line ")) for li in doc.iter("li")]
    assert labels == sorted(labels) and labels[0] > 1


def test_an_interrupted_report_resumes_its_gifs(run, tmp_path, monkeypatch):
    """Ctrl-C while the GIFs render: the next report draws only the missing ones, and the same page."""
    from vistrack.baselines.reports import tournament_gifs

    _, out = run
    part = copy_results(out, tmp_path / "part")
    real, calls = tournament_gifs._render, []

    def interrupted(job):
        if len(calls) == 3:
            raise KeyboardInterrupt
        calls.append(job[3])
        return real(job)

    monkeypatch.setattr(tournament_gifs, "_render", interrupted)
    with pytest.raises(KeyboardInterrupt):
        write_report(part, workers=1)
    drawn = {p: p.stat().st_mtime_ns for p in (part / "gifs").rglob("*.gif")}
    assert len(drawn) == 3 and {str(p) for p in drawn} == set(calls)
    calls.clear()
    monkeypatch.setattr(tournament_gifs, "_render", lambda job: (calls.append(job[3]), real(job))[1])
    write_report(part, workers=1)
    total = len(list((out / "gifs").rglob("*.gif")))
    assert len(calls) == total - 3 and not set(calls) & {str(p) for p in drawn}
    assert all(p.stat().st_mtime_ns == t for p, t in drawn.items())
    assert (part / "report.html").read_bytes() == (out / "report.html").read_bytes()


def test_unfinished_run_shows_what_it_has_and_counts_the_missing(run, tmp_path, capsys):
    cfg, out = run
    lines = (out / RESULTS).read_text().splitlines()
    part = copy_results(out, tmp_path / "part", lines[:10])
    with open(part / RESULTS, "a") as f:
        f.write(lines[10][:40])  # a run still writing: a torn last line
    assert main(["report", str(part), "--no-progress", "--workers", "1"]) == 0
    assert f"10 of {TOTAL} episodes, {TOTAL - 10} missing" in capsys.readouterr().err
    kept = [json.loads(x) for x in lines[:10]]
    missing = {m.label: len([1 for p, e in cfg.matchups(m) for s in cfg.seeds
                             if not any((r["pursuer"], r["evader"], r["map"], r["seed"]) == (p, e, m.label, s)
                                        for r in kept)]) for m in cfg.maps}
    doc = parse((part / "report.html").read_text())
    notice = next(n for n in doc.iter("p") if "notice" in n.attrs.get("class", "")).all_text()
    assert f"Incomplete run: 10 of {TOTAL} episodes, {TOTAL - 10} missing" in notice
    for label, n in missing.items():
        assert (f"{label} {n}" in notice) == (n > 0)
    counts = [int(cells(b)[3].attrs["data-sort"]) for b in bodies(doc.find_id("matchup-table"))]
    assert len(counts) == 8 and sum(counts) == 10  # every planned matchup has a row, played or not
    per = defaultdict(int)
    for r in kept:
        per[(r["map"], r["pursuer"], r["evader"])] += 1
    table = doc.find_id("summary-pursuers")
    noted = 0
    for body in bodies(table):
        cs = cells(body)
        name = cs[1].all_text().strip()
        pursuer = next(p.name for p in cfg.pursuers if p.name == name)
        for m, cell in zip(cfg.maps, cs[2:2 + len(cfg.maps)], strict=True):
            text = cell.all_text()
            if text.strip() == "—":
                continue
            done = sum(per[(m.label, pursuer, e.name)] == len(cfg.seeds) for e in cfg.evaders)
            assert (f"{done} of {len(cfg.evaders)} evaders done" in text) == (done < len(cfg.evaders)), text
            noted += done < len(cfg.evaders)
    assert noted  # 10 of 24 rows: some pursuer has an unfinished map
    assert "pending" not in (out / "leaderboard.md").read_text()


def test_report_errors_are_one_line(tmp_path, capsys):
    assert main(["report", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert "holds no tournament results" in err and "\n" not in err
    (tmp_path / RESULTS).write_text("")
    assert main(["report", str(tmp_path)]) == 2
    assert "has results.jsonl but no config.json" in capsys.readouterr().err
    (tmp_path / "config.json").write_text("{\"config_hash\": 1}")
    assert main(["report", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert "is not a tournament's config.json" in err and "\n" not in err
    assert main(["report", str(tmp_path), "--gifs", "-1"]) == 2


@pytest.mark.parametrize(("change", "expect"), [
    ({"pursuer": "no-such-policy"}, "matchup 'no-such-policy' vs"),
    ({"map": "nomap"}, "map 'nomap' is not one of the config's"),
    ({"seed": 99}, "seed 99 is not one of the config's"),
    ({"seed": "7"}, "field 'seed' is '7', not an integer"),  # (a seed of the config: "0" repeats line 4's key)
    ({"tracking_time": "fast"}, "field 'tracking_time' is 'fast'"),
    ({"tracking_time": float("nan")}, "field 'tracking_time' is nan"),
    ({"winner": "draw"}, "field 'winner' is 'draw'"),
    ({"winner": None, "drop": True}, "the row has no field 'winner'"),
    ({"start": {"pursuer_0": [1.0]}}, "field 'start'"),
    ({"broke_at": "here"}, "field 'broke_at'"),
    ({"t_star": -1}, "field 't_star' is -1"),
])
def test_a_damaged_row_of_this_config_is_refused_by_line_and_field(run, tmp_path, capsys, change, expect):
    """A row with this config's hash that does not fit it (a damaged or hand-edited file) is neither
    counted nor dropped silently: one line naming the file, the line and the field."""
    _, out = run
    lines = (out / RESULTS).read_text().splitlines()
    row = json.loads(lines[4])
    if change.pop("drop", False):
        for k in change:
            del row[k]
    else:
        row.update(change)
    lines[4] = json.dumps(row)
    part = copy_results(out, tmp_path / "bad", lines)
    assert main(["report", str(part), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "Traceback" not in err, err
    assert "results.jsonl' line 5: " in err and expect in err and "damaged" in err, err
    assert not (part / "report.html").exists()


def test_gif_replays_the_recorded_episode(run):
    """The replay behind a GIF against play()'s own recording of the same episode."""
    from PIL import Image

    from vistrack.baselines.figures.episode_gif import frame_steps, replay
    from vistrack.baselines.reports.tournament_gifs import STYLE
    from vistrack.baselines.tournament.runner import map_env_kwargs
    from vistrack.policies.play import play

    cfg, out = run
    index = json.loads((out / "gifs" / "index.json").read_text())
    assert index["files"] and all(f["matches"] for f in index["files"].values())
    rows = read_rows(out / RESULTS)
    for row in (min(rows, key=lambda r: r["tracking_time"]), max(rows, key=lambda r: r["tracking_time"])):
        kw = map_env_kwargs(cfg, next(m for m in cfg.maps if m.label == row["map"]))
        lineup = {"pursuer_0": row["pursuer"], "evader_0": row["evader"]}
        rep = replay(row, kw, lineup)
        (ref,) = play(lineup, [row["seed"]], env_kwargs=kw, starts={row["seed"]: row["start"]}, record=True)
        track = np.stack([ref.trajectory["pursuer_0"], ref.trajectory["evader_0"]], axis=1)
        assert rep.matches and rep.steps == ref.steps == row["steps"]
        np.testing.assert_array_equal(rep.positions[:len(track)], track)
        if row["winner"] == "evader":
            assert len(rep.positions) == len(track) + 1 and not rep.seen[-1].any()
            np.testing.assert_allclose(rep.positions[-1, 1], row["broke_at"])
    gif = next((out / "gifs").rglob("*.gif"))
    with Image.open(gif) as im:
        assert im.n_frames >= 2 and im.width == STYLE["width"] and im.is_animated
    assert frame_steps(600, 48)[-1] == 600 and len(frame_steps(600, 48)) <= 48
    assert frame_steps(0, 48) == [0]


def test_a_long_caption_wraps_and_is_never_cut(run, tmp_path):
    """A caption wider than the GIF goes onto more lines of the strip; every word is kept and no text
    pixel touches the right edge (a cut line would)."""
    from PIL import Image

    from vistrack.baselines.figures.episode_gif import CAPTION_PX, TEXT, replay, wrap, write_gif
    from vistrack.baselines.tournament.runner import map_env_kwargs

    cfg, out = run
    row = read_rows(out / RESULTS)[0]
    kw = map_env_kwargs(cfg, next(m for m in cfg.maps if m.label == row["map"]))
    rep = replay(row, kw, {"pursuer_0": row["pursuer"], "evader_0": row["evader"]})
    text = "office: ppo-pursuer-population vs ppo-evader-field-distance, seed 12, 30.0 s (pursuer wins)"
    sizes = {}
    for caption in ("", "short", text):
        write_gif(rep, kw["map"], tmp_path / "g.gif", caption=caption, width=288, max_frames=3)
        with Image.open(tmp_path / "g.gif") as im:
            sizes[caption] = im.size
            frame = np.array(im.convert("RGB"))
    lines = wrap(text, 288 - 6)
    assert len(lines) >= 2 and " ".join(lines) == text
    assert sizes["short"][1] - sizes[""][1] == CAPTION_PX
    assert sizes[text][1] - sizes[""][1] == CAPTION_PX * len(lines)
    strip = frame[:CAPTION_PX * len(lines)]
    ink = np.all(strip == TEXT, axis=2)
    assert all(ink[i * CAPTION_PX:(i + 1) * CAPTION_PX].any() for i in range(len(lines)))  # every line drawn
    assert not ink[:, -3:].any(), "a caption line runs off the right edge"


def test_files_of_the_config_are_found_beside_it(tmp_path, monkeypatch):
    """A JSON map named relative to its config: found through report_settings.json, by --config, or
    reported (no GIFs of that map, the rest of the page as usual)."""
    from vistrack.envs.maps import load_map
    from vistrack.envs.maps.io import save_map

    conf = tmp_path / "conf"
    (conf / "maps").mkdir(parents=True)
    save_map(load_map("pillars"), conf / "maps" / "arena.json")
    raw = {**TINY, "episodes": 1, "policies": {"pursuers": ["greedy"], "evaders": ["random"]},
           "maps": [{"name": "maps/arena.json"}, {"name": "office"}]}
    cfg = tconfig.from_dict(raw, base=conf, source=str(conf / "t.toml"))
    (conf / "t.toml").write_text("")  # the source file exists: its folder is recorded
    out = tmp_path / "out"
    run_tournament(cfg, out, progress=False)
    monkeypatch.chdir(tmp_path)
    rep = write_report(out, config=cfg, workers=1)
    assert {g.parent.name for g in rep.gifs} == {"0-arena", "1-office"}
    (out / "report_settings.json").unlink()
    shutil.rmtree(out / "gifs")  # (GIFs already drawn would be reused)
    rep = write_report(out, workers=1)  # nothing says where the config was
    assert {g.parent.name for g in rep.gifs} == {"1-office"}
    text = rep.page.read_text()
    assert "map file &#39;maps/arena.json&#39;" in text and "not found" in text
    assert "heatmap of map arena" in text
    rep = write_report(out, workers=1, config_dir=conf)
    assert {g.parent.name for g in rep.gifs} == {"0-arena", "1-office"}
    assert "not found" not in rep.page.read_text()


def test_page_builder_escapes_and_is_deterministic():
    from vistrack.baselines.reports import html_page as h

    evil = '<script>alert("x")</script>'
    page = h.Page(evil, [h.Section(evil, "s", [
        h.Table("t", [h.Column(evil, facets={"map": evil})],
                [h.Row([h.Cell(evil, title=evil, note=evil, href="a.html")], facets={"map": evil},
                       details=[h.Paragraph(evil), h.Dots([h.Dot(1.0, title=evil)], 2.0)])]),
        h.Definitions([(evil, evil)]), h.Code(evil, summary=evil), h.Notice(evil),
        h.Records([h.Record("r1", evil, evil)]),
    ])], facets=[h.Facet("map", "maps", [evil])])
    html = h.render(page)
    assert "<script>alert" not in html and html.count("<script>") == 1
    assert h.render(page) == html
    dots = h.Dots([h.Dot(v) for v in (1.0, 1.0, 1.0, 2.0)], 2.0, width=100)
    placed, depth = dots.layout()
    assert depth == 2 and [p["level"] for p in placed] == [0, 1, 2, 0] and placed[-1]["x"] == 100
    assert math.isclose(float(h._px(5.0, 10.0, 100)), 50.0) and h._px(float("nan"), 1.0, 10) == "0.0"


def test_rows_page_anchor_names_are_unique(run):
    _, out = run
    for page in (out / "rows").glob("*.html"):
        ids = [n.attrs["id"] for n in parse(page.read_text()).iter() if "id" in n.attrs]
        assert len(ids) == len(set(ids))
    ids = [n.attrs["id"] for n in parse((out / "report.html").read_text()).iter() if "id" in n.attrs]
    assert len(ids) == len(set(ids))
    assert os.path.getsize(out / "report.html") < 2_000_000


def test_a_second_report_writer_waits_for_the_first(run, tmp_path, capsys):
    """Two processes writing one folder's report (a tournament's end and a `vistrack report`, or two
    resumed runs) take turns: the second waits while another holds the report lock, then writes a
    whole page."""
    import subprocess
    import sys
    import threading
    import time

    from vistrack.baselines.reports.tournament_report import PAGE, REPORT_LOCK

    _, src = run
    out = copy_results(src, tmp_path / "copy")
    holder = subprocess.Popen(  # holds the lock until its stdin closes
        [sys.executable, "-c", "import sys; from filelock import FileLock; lock = FileLock(sys.argv[1]); "
         "lock.acquire(); print('held', flush=True); sys.stdin.read()", str(out / REPORT_LOCK)],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    writer = threading.Thread(target=write_report, args=(out,), kwargs={"workers": 1})
    try:
        assert holder.stdout is not None and holder.stdout.readline().strip() == "held"
        writer.start()
        for _ in range(600):
            if "waiting for another process to finish writing the report" in capsys.readouterr().err:
                break
            time.sleep(0.05)
        else:
            raise AssertionError("the second writer did not wait")
        time.sleep(0.5)
        assert writer.is_alive() and not (out / PAGE).exists(), "written while another writer held the lock"
    finally:
        assert holder.stdin is not None
        holder.stdin.close()
        holder.wait(timeout=60)
        writer.join(timeout=300)
    assert not writer.is_alive()
    assert (out / PAGE).read_text().rstrip().endswith("</html>")
    assert not [p for p in out.rglob("*.tmp*")]
