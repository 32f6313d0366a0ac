"""End-to-end tournaments: a tiny one checked against its episode rows, resume after a kill."""

from __future__ import annotations

import csv
import dataclasses
import math
import os
import signal
import statistics
import subprocess
import sys
import time
from collections import defaultdict

import pytest
from scipy import stats as sstats

from vistrack.baselines.reports.tournament_report import write_report
from vistrack.baselines.tournament import tournament_config as tconfig
from vistrack.baselines.tournament.runner import run_tournament
from vistrack.baselines.tournament.store import RESULTS, read_rows

TINY = {
    "episodes": 3, "dt": 0.1, "max_cycles": 50, "workers": 1, "gifs": 1,
    "policies": {"pursuers": ["corner", "greedy"], "evaders": ["random", "tangent"]},
    "maps": [{"name": "corner", "wedge_deg": 90, "starts": "finite"}, {"name": "office"}],
}
TINY_TOML = """
episodes = 3
dt = 0.1
max_cycles = 50
workers = 1
gifs = 0
[policies]
pursuers = ["corner", "greedy"]
evaders = ["random", "tangent"]
[[maps]]
name = "corner"
wedge_deg = 90
starts = "finite"
[[maps]]
name = "office"
"""
TOTAL = 2 * 2 * 2 * 3  # maps x pursuers x evaders x episodes


def by_key(rows):
    return {(r["pursuer"], r["evader"], r["map"], r["seed"]): r for r in rows}


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """An uninterrupted run of TINY: (config, out folder, rows by key)."""
    cfg = tconfig.from_dict(TINY)
    out = tmp_path_factory.mktemp("reference")
    summary = run_tournament(cfg, out, progress=False)
    assert (summary.total, summary.resumed, summary.played) == (TOTAL, 0, TOTAL)
    assert 0 < summary.cpu_s and 0 < summary.wall_s
    rows = read_rows(out / RESULTS)
    assert len(rows) == TOTAL
    return cfg, out, by_key(rows)


def test_rows_share_starts_and_carry_t_star(reference):
    cfg, _, rows = reference
    starts = defaultdict(set)
    for (p, _e, m, seed), r in rows.items():
        assert r["config_hash"] == cfg.hash
        assert r["winner"] in ("evader", "pursuer")
        assert (r["broke_at"] is None) == (r["winner"] == "pursuer")
        assert math.isclose(r["tracking_time"], r["steps"] * cfg.dt)
        starts[(m, seed)].add(tuple((a, tuple(v)) for a, v in sorted(r["start"].items())))
        if m == "office":
            assert r["t_star"] is None and r["ratio"] is None
            continue
        t_star = r["t_star"]  # finite: starts = "finite"
        assert 0 < t_star < math.inf
        cap = min(t_star, cfg.horizon)
        assert r["ratio"] == pytest.approx(r["tracking_time"] / cap)
        if p == "corner":  # the optimal pursuer's guarantee, up to two control periods
            assert r["tracking_time"] >= cap - 2 * cfg.dt - 1e-9, r
    assert all(len(s) == 1 for s in starts.values()), "every matchup of a map starts alike"
    assert len({next(iter(s)) for (m, _), s in starts.items() if m == "office"}) == 3


def test_leaderboard_matches_rows(reference):
    cfg, out, rows = reference
    rep = write_report(out, config=cfg)
    groups = defaultdict(list)
    for r in rows.values():
        groups[(r["map"], r["pursuer"], r["evader"])].append(r)
    with open(rep.leaderboard_csv) as f:
        lines = list(csv.DictReader(f))
    assert len(lines) == len(groups) == 8
    for line in lines:
        rs = groups[(line["map"], line["pursuer"], line["evader"])]
        ts = [r["tracking_time"] for r in rs]
        mean = sum(ts) / len(ts)
        half = sstats.t.ppf(0.975, len(ts) - 1) * statistics.stdev(ts) / math.sqrt(len(ts))
        assert int(line["n"]) == 3
        assert float(line["mean"]) == pytest.approx(mean, rel=1e-5)
        assert float(line["ci_low"]) == pytest.approx(max(0.0, mean - half), rel=1e-5, abs=1e-6)
        assert float(line["ci_high"]) == pytest.approx(min(cfg.horizon, mean + half), rel=1e-5, abs=1e-6)
        assert float(line["escape_rate"]) == pytest.approx(sum(r["winner"] == "evader" for r in rs) / 3)
        if line["map"] == "corner":
            ratios = [r["ratio"] for r in rs]
            escaped = [r["ratio"] for r in rs if r["winner"] == "evader"]  # held ones are censored
            assert line["mean_ratio"] == "" if not escaped else \
                float(line["mean_ratio"]) == pytest.approx(sum(escaped) / len(escaped), rel=1e-5)
            assert float(line["min_ratio"]) == pytest.approx(min(ratios), rel=1e-5)
            assert int(line["censored"]) == 3 - len(escaped)
        else:
            assert line["mean_ratio"] == line["min_ratio"] == line["censored"] == ""
    md = rep.leaderboard_md.read_text()
    for m in ("corner", "office"):  # the best pursuer by worst case, straight from the rows
        worst = {p: min(sum(r["tracking_time"] for r in groups[(m, p, e)]) / 3 for e in ("random", "tangent"))
                 for p in ("corner", "greedy")}
        best = max(worst, key=lambda p: (worst[p], p == "corner"))  # ties: the md breaks them by escape rate
        section = md.split(f"## Map `{m}`")[1].split("Pursuers by worst case:")[1]
        first = section.split("| 1 | `")[1].split("`")[0]
        assert worst[first] == pytest.approx(worst[best])
    assert [p.name for p in rep.heatmaps] == ["heatmap_corner.png", "heatmap_office.png"]
    assert all(0 < g.stat().st_size < 1_000_000 for g in rep.gifs)
    for m, heat in zip(("corner", "office"), rep.heatmaps, strict=True):  # one featured GIF per map (gifs = 1)
        section = md.split(f"## Map `{m}`")[1].split("## Map")[0]
        links = [g for g in rep.gifs if f"]({g.relative_to(out).as_posix()})" in section]
        assert heat.name in section and len(links) == 1, section[:400]


def test_restricted_policy_plays_only_its_maps(tmp_path):
    raw = {**TINY, "episodes": 1, "policies": {"pursuers": ["greedy", {"name": "corner", "maps": ["corner"]}],
                                               "evaders": ["random"]}}
    cfg = tconfig.from_dict(raw)
    run_tournament(cfg, tmp_path, progress=False)
    keys = {(r["pursuer"], r["map"]) for r in read_rows(tmp_path / RESULTS)}
    assert keys == {("greedy", "corner"), ("greedy", "office"), ("corner", "corner")}


def test_interrupted_pool_run_resumes_to_the_same_rows(reference, tmp_path):
    """Two worker processes, interrupted after 5 rows, restarted: exactly the reference rows."""
    cfg, _, ref = reference
    cfg2 = dataclasses.replace(cfg, workers=2)

    def interrupt(row, seen=[]):  # noqa: B006  (counts rows across calls)
        seen.append(row)
        if len(seen) == 5:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_tournament(cfg2, tmp_path, progress=False, on_row=interrupt)
    assert len(read_rows(tmp_path / RESULTS)) == 5
    summary = run_tournament(cfg2, tmp_path, progress=False)
    assert (summary.resumed, summary.played) == (5, TOTAL - 5)
    rows = read_rows(tmp_path / RESULTS)
    assert len(rows) == TOTAL and by_key(rows) == ref


def test_killed_cli_run_resumes_to_the_same_rows(reference, tmp_path):
    """SIGKILL a `vistrack tournament` process partway, tear its last line, restart it."""
    cfg_file = tmp_path / "tiny.toml"
    cfg_file.write_text(TINY_TOML)
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "vistrack.baselines.cli", "tournament", str(cfg_file), "--out", str(out),
           "--no-progress"]
    env = {**os.environ, "SDL_VIDEODRIVER": "dummy", "MPLBACKEND": "Agg"}
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    results = out / RESULTS
    deadline = time.monotonic() + 60
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            if results.exists() and results.read_bytes().count(b"\n") >= 4:
                break
            time.sleep(0.01)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    done = len(read_rows(results))
    assert 4 <= done < TOTAL, f"the kill should land partway, got {done} of {TOTAL} rows"
    with open(results, "a") as f:  # as if killed in the middle of a write
        f.write('{"config_hash": "' + tconfig.load(cfg_file).hash + '", "pursuer": "gre')
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=120, check=False)
    assert proc.returncode == 0, proc.stderr
    assert f"resumed: {done} episodes were already done, played {TOTAL - done}" in proc.stderr
    rows = read_rows(results)
    assert len(rows) == TOTAL and by_key(rows) == reference[2]
    assert results.read_text().count("\n") == TOTAL  # the torn line is gone, no duplicates


def test_batched_matchups_give_the_scalar_rows(tmp_path):
    """Matchups whose policies all have exact batched forms play as batches: the same rows."""
    from vistrack.baselines.tournament.runner import plan, prepare_map

    cfg = tconfig.from_dict({**TINY, "episodes": 5, "gifs": 0, "policies": {
        "pursuers": ["greedy", "keep-distance", "corner"], "evaders": ["random", "waypoints"]}})
    runs = {m.label: prepare_map(cfg, m) for m in cfg.maps}
    tasks = plan(cfg, runs, lambda key: False, workers=1)
    from vistrack.policies import make_batch
    from vistrack.policies.play_batch import exact_batch

    corner = exact_batch(make_batch("corner", "pursuer_0"))  # batched once its vectorised form exists
    assert {(t.pursuer, t.batch) for t in tasks} == {("greedy", True), ("keep-distance", True), ("corner", corner)}
    assert all(len(t.seeds) == 5 for t in tasks if t.batch)
    rows = {}
    for batch in (True, False):
        run_tournament(cfg, tmp_path / str(batch), progress=False, batch=batch)
        rows[batch] = by_key(read_rows(tmp_path / str(batch) / RESULTS))
    assert len(rows[True]) == 2 * 3 * 2 * 5 and rows[True] == rows[False]


def test_learned_and_max_min_matchups_batch_and_give_the_scalar_rows(tmp_path):
    """Learned policies (exact_forward) and max-min-escape (its vectorised form) play on the batch
    too: the whole results file equals the --no-batch run's."""
    import vistrack.baselines  # noqa: F401  (registers the learned policies)
    from vistrack.baselines.tournament.runner import plan, prepare_map

    cfg = tconfig.from_dict({**TINY, "episodes": 4, "gifs": 0, "max_cycles": 80, "policies": {
        "pursuers": ["max-min-escape", "ppo-pursuer-population"], "evaders": ["ppo-evader-greedy", "to-corner"]}})
    runs = {m.label: prepare_map(cfg, m) for m in cfg.maps}
    assert all(t.batch for t in plan(cfg, runs, lambda key: False, workers=1))
    rows = {}
    for batch in (True, False):
        run_tournament(cfg, tmp_path / str(batch), progress=False, batch=batch)
        rows[batch] = by_key(read_rows(tmp_path / str(batch) / RESULTS))
    assert len(rows[True]) == 2 * 2 * 2 * 4 and rows[True] == rows[False]
    assert {r["winner"] for r in rows[True].values()} == {"pursuer", "evader"}


def test_two_runs_into_one_folder_never_write_a_row_twice(reference, tmp_path):
    """Two `vistrack tournament` processes started together into one new folder: one plays, the
    other is refused (naming the first's pid) and writes nothing; the rows are the reference's."""
    cfg_file = tmp_path / "tiny.toml"
    cfg_file.write_text(TINY_TOML)
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "vistrack.baselines.cli", "tournament", str(cfg_file), "--out", str(out),
           "--no-progress"]
    env = {**os.environ, "SDL_VIDEODRIVER": "dummy", "MPLBACKEND": "Agg"}
    procs = [subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
             for _ in range(2)]
    errs = [p.communicate(timeout=300)[1] for p in procs]
    codes = sorted(p.returncode for p in procs)
    said = "\n".join(f"--- exit {p.returncode}:\n{e}" for p, e in zip(procs, errs, strict=True))
    rows = read_rows(out / RESULTS)
    assert len(rows) == TOTAL and by_key(rows) == reference[2], said  # never a row twice, whatever the timing
    if codes == [0, 0]:
        # on a loaded machine the second may only reach the folder after the first has finished and
        # released it: then it is a resume that finds everything done (the refusal itself is tested
        # deterministically in test_tournament_store.py)
        assert any(f"resumed: {TOTAL} episodes were already done, played 0" in e for e in errs), said
    else:
        assert codes == [0, 2], said
        winner, loser = (0, 1) if procs[0].returncode == 0 else (1, 0)
        line = errs[loser].strip().splitlines()[-1]
        assert line.startswith("vistrack tournament: error: results folder") and "Traceback" not in errs[loser]
        assert f"in use by another tournament (pid {procs[winner].pid} on " in line
    again = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=120, check=False)
    assert again.returncode == 0 and f"resumed: {TOTAL} episodes were already done, played 0" in again.stderr


def test_rows_another_run_wrote_meanwhile_count_as_done_not_played(reference, tmp_path, monkeypatch):
    """Two runs started together into a new folder: the second plans every episode (the folder is
    empty), but the first finishes before the second's first row. The second then writes no row
    twice and reports every episode as already done, none as played (it once said "played 24")."""
    from vistrack.baselines.tournament import runner

    cfg, _, rows = reference
    out = tmp_path / "new"
    real = runner.execute_local

    def first_run_finishes_meanwhile(tasks, n_workers):
        done = list(real(tasks, n_workers))  # this run plays everything it planned ...
        monkeypatch.setattr(runner, "execute_local", real)
        first = run_tournament(cfg, out, progress=False, workers=1)  # ... while another fills the folder
        assert first.played == TOTAL
        yield from done

    monkeypatch.setattr(runner, "execute_local", first_run_finishes_meanwhile)
    second = run_tournament(cfg, out, progress=False, workers=1)
    assert (second.resumed, second.played) == (TOTAL, 0)
    assert by_key(read_rows(out / RESULTS)) == rows and len(read_rows(out / RESULTS)) == TOTAL
