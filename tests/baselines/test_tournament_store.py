"""The tournament's results store and leaderboard statistics, without playing episodes."""

from __future__ import annotations

import json
import math
import statistics

import pytest
from scipy import stats as sstats

from vistrack.baselines.evaluation import stats
from vistrack.baselines.tournament import leaderboard
from vistrack.baselines.tournament.store import OWNER, RESULTS, ResultsStore, discard, read_rows
from vistrack.envs.errors import InputError

IDENTITY = {"maps": ["a"], "seeds": [0, 1]}


def fake_row(pursuer: str, evader: str, m: str, seed: int, t: float, winner: str,
             ratio: float | None = None) -> dict:
    return {"pursuer": pursuer, "evader": evader, "map": m, "seed": seed, "tracking_time": t,
            "winner": winner, "ratio": ratio}


def test_rows_stream_and_reload(tmp_path):
    with ResultsStore(tmp_path, "h1", IDENTITY) as store:
        store.append(fake_row("p", "e", "a", 0, 1.5, "evader"))
        # flushed per row: readable before close
        assert [r["seed"] for r in read_rows(tmp_path / RESULTS)] == [0]
        store.append(fake_row("p", "e", "a", 1, 2.0, "pursuer"))
        store.append(fake_row("p", "e", "a", 1, 9.0, "pursuer"))  # a known key is not written twice
    again = ResultsStore(tmp_path, "h1", IDENTITY)
    assert len(again) == 2 and ("p", "e", "a", 1) in again
    assert all(r["config_hash"] == "h1" for r in read_rows(tmp_path / RESULTS))
    assert again.rows[("p", "e", "a", 1)]["tracking_time"] == 2.0


@pytest.mark.parametrize("tail", ['{"pursuer": "p", "eva', '{"pursuer": "p"}'], ids=["cut", "no-newline"])
def test_truncated_last_line_is_dropped_and_cut(tmp_path, tail):
    with ResultsStore(tmp_path, "h1", IDENTITY) as store:
        store.append(fake_row("p", "e", "a", 0, 1.5, "evader"))
    good = (tmp_path / RESULTS).read_bytes()
    with open(tmp_path / RESULTS, "a") as f:
        f.write(tail)
    with ResultsStore(tmp_path, "h1", IDENTITY) as store:
        assert len(store) == 1
        assert (tmp_path / RESULTS).read_bytes() == good  # the torn tail is cut before appending
        store.append(fake_row("p", "e", "a", 1, 2.0, "pursuer"))
    assert [r["seed"] for r in read_rows(tmp_path / RESULTS)] == [0, 1]


def test_damaged_middle_line_is_an_error(tmp_path):
    with ResultsStore(tmp_path, "h1", IDENTITY) as store:
        store.append(fake_row("p", "e", "a", 0, 1.5, "evader"))
    text = (tmp_path / RESULTS).read_text()
    (tmp_path / RESULTS).write_text("garbage\n" + text)
    with pytest.raises(ValueError, match="line 1 is not a JSON row"):
        ResultsStore(tmp_path, "h1", IDENTITY)


def test_other_config_is_refused_and_nothing_is_touched(tmp_path):
    with ResultsStore(tmp_path, "h1", IDENTITY) as store:
        store.append(fake_row("p", "e", "a", 0, 1.5, "evader"))
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    with pytest.raises(ValueError, match=r"results of config 'h1'.*differing config fields: seeds"):
        ResultsStore(tmp_path, "h2", {"maps": ["a"], "seeds": [0, 1, 2]})
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before
    (tmp_path / "config.json").unlink()  # even without config.json the rows' hash is checked
    with pytest.raises(ValueError, match="holds results of config 'h1'"):
        ResultsStore(tmp_path, "h2", IDENTITY)
    assert not (tmp_path / "config.json").exists()
    assert (tmp_path / RESULTS).read_bytes() == before[RESULTS]


def test_nothing_written_before_the_first_row(tmp_path):
    out = tmp_path / "out"
    ResultsStore(out, "h1", IDENTITY).close()
    assert not out.exists()
    with ResultsStore(out, "h1", IDENTITY) as store:
        store.append(fake_row("p", "e", "a", 0, 1.5, "evader"))
    assert json.loads((out / "config.json").read_text()) == {"config_hash": "h1", "config": IDENTITY}
    (out / RESULTS).unlink()  # config.json without rows: another config may take the folder
    with ResultsStore(out, "h2", {"seeds": [5]}) as store:
        store.append(fake_row("p", "e", "a", 5, 1.0, "pursuer"))
    assert json.loads((out / "config.json").read_text())["config_hash"] == "h2"


def test_rows_are_strict_json(tmp_path):
    with ResultsStore(tmp_path, "h1", IDENTITY) as store, pytest.raises(ValueError):
        store.append(fake_row("p", "e", "a", 0, math.inf, "evader"))


def test_t_interval_matches_scipy():
    xs = [1.0, 2.5, 2.0, 4.0, 3.5]
    mean, lo, hi = stats.t_interval(xs)
    ref = sstats.t.interval(0.95, len(xs) - 1, loc=statistics.mean(xs), scale=sstats.sem(xs))
    assert mean == pytest.approx(statistics.mean(xs))
    assert (lo, hi) == pytest.approx(ref)
    assert math.isnan(stats.t_interval([3.0])[1])
    assert stats.t_interval([2.0, 2.0])[1:] == (2.0, 2.0)


def test_rankings_worst_and_best_case():
    rows = []
    # pursuer "strong" tracks 10 s vs "e1", 6 s vs "e2"; "weak" 12 s vs e1, 1 s vs e2.
    for seed, jitter in enumerate((0.0, 0.5, -0.5)):
        rows += [fake_row("strong", "e1", "m", seed, 10 + jitter, "pursuer"),
                 fake_row("strong", "e2", "m", seed, 6 + jitter, "evader"),
                 fake_row("weak", "e1", "m", seed, 12 + jitter, "pursuer"),
                 fake_row("weak", "e2", "m", seed, 1 + jitter, "evader", ratio=0.5 + seed)]
    st = leaderboard.matchup_stats(rows)
    assert [(s.pursuer, s.evader) for s in leaderboard.rank_pursuers(st, "m")] == [("strong", "e2"),
                                                                                   ("weak", "e2")]
    assert [(s.evader, s.pursuer) for s in leaderboard.rank_evaders(st, "m")] == [("e2", "weak"),
                                                                                  ("e1", "strong")]
    weak_e2 = next(s for s in st if (s.pursuer, s.evader) == ("weak", "e2"))
    assert weak_e2.escape_rate == 1.0 and weak_e2.mean == pytest.approx(1.0)
    assert weak_e2.mean_ratio == pytest.approx(1.5) and weak_e2.min_ratio == pytest.approx(0.5)
    assert weak_e2.censored == 0 and next(s for s in st if s.pursuer == "strong").censored is None
    md = leaderboard.markdown(st)
    assert "| 1 | `strong` | 6.0 (e2) | 6.0 |" in md
    assert "| `weak` | 12.0 [10.8, 13.2] (0%) | 1.0 [-0.2, 2.2] (100%) |" in md
    clipped = {(s.pursuer, s.evader): s for s in leaderboard.matchup_stats(rows, horizon=12.5)}
    assert clipped[("weak", "e2")].ci_low == 0.0 and clipped[("weak", "e1")].ci_high == 12.5
    assert clipped[("weak", "e2")].ci_high == pytest.approx(weak_e2.ci_high)


def test_ratio_mean_leaves_out_the_episodes_held_to_the_horizon():
    # T* 2.74 s: two escapes at ratios 1.1 and 1.3, two episodes held to the 30 s horizon (ratio 10.95)
    rows = [fake_row("p", "e", "corner", s, t, w, ratio=t / 2.74)
            for s, (t, w) in enumerate([(1.1 * 2.74, "evader"), (30.0, "pursuer"), (1.3 * 2.74, "evader"),
                                        (30.0, "pursuer")])]
    (s,) = leaderboard.matchup_stats(rows, horizon=30.0)
    assert s.mean_ratio == pytest.approx(1.2) and s.min_ratio == pytest.approx(1.1) and s.censored == 2
    md = leaderboard.markdown([s])
    assert "1.20 (min 1.10; 2 held)" in md and "10.9" not in md.split("Ratio of tracking time")[1]
    held = [fake_row("p", "e2", "corner", k, 30.0, "pursuer", ratio=30.0 / 2.74) for k in range(3)]
    (h,) = leaderboard.matchup_stats(held, horizon=30.0)
    assert h.mean_ratio is None and h.censored == 3 and "— (min 10.95; 3 held)" in leaderboard.markdown([h])


def test_csv_round_trip(tmp_path):
    rows = [fake_row("p", "e", "m", s, t, w) for s, (t, w) in enumerate([(1.0, "evader"), (3.0, "pursuer")])]
    st = leaderboard.matchup_stats(rows)
    leaderboard.write_csv(st, tmp_path / "lb.csv")
    import csv

    with open(tmp_path / "lb.csv") as f:
        (rec,) = list(csv.DictReader(f))
    assert float(rec["mean"]) == 2.0 and float(rec["escape_rate"]) == 0.5 and rec["mean_ratio"] == ""
    assert float(rec["ci_high"]) == pytest.approx(2.0 + sstats.t.ppf(0.975, 1) * 1.0)
    json.dumps(rec)


def test_ranking_ties_fall_back_to_the_mean_over_opponents():
    rows = []
    for seed in range(2):  # every matchup starts at the horizon (30 s): all tied
        rows += [fake_row("b", "e1", "m", seed, 30.0, "pursuer"), fake_row("a", "e1", "m", seed, 30.0, "pursuer"),
                 fake_row("b", "e2", "m", seed, 30.0, "pursuer"), fake_row("a", "e2", "m", seed, 30.0, "pursuer"),
                 fake_row("b", "e3", "m", seed, 30.0, "pursuer"), fake_row("a", "e3", "m", seed, 30.0, "pursuer")]
    rows[-1]["tracking_time"] = 29.0  # "a" vs e3 seed 1: now "a" has the lower worst case
    st = leaderboard.matchup_stats(rows)
    assert [s.pursuer for s in leaderboard.rank_pursuers(st, "m")] == ["b", "a"]
    rows[-1]["tracking_time"] = 30.0
    st = leaderboard.matchup_stats(rows)
    assert [s.pursuer for s in leaderboard.rank_pursuers(st, "m")] == ["a", "b"]  # all tied: by name
    assert [s.evader for s in leaderboard.rank_evaders(st, "m")] == ["e1", "e2", "e3"]
    rows[2]["tracking_time"] = 20.0  # "b" vs e2 seed 0: e2 is now the best evader by best case
    st = leaderboard.matchup_stats(rows)
    assert leaderboard.rank_evaders(st, "m")[0].evader == "e2"
    rows = [fake_row("b", "e1", "m", 0, 20.0, "pursuer"), fake_row("z", "e1", "m", 0, 20.0, "pursuer"),
            fake_row("b", "e2", "m", 0, 25.0, "pursuer"), fake_row("z", "e2", "m", 0, 30.0, "pursuer")]
    st = leaderboard.matchup_stats(rows)
    assert [s.pursuer for s in leaderboard.rank_pursuers(st, "m")] == ["z", "b"]  # equal worst, better mean
    assert [s.evader for s in leaderboard.rank_evaders(st, "m")] == ["e1", "e2"]


# ------------------------------------------------------------ one writer per folder, no episode twice

HOLD = """
import sys, time
from vistrack.baselines.tournament.store import ResultsStore
store = ResultsStore(sys.argv[1], "h1", {})
store.append({"pursuer": "p", "evader": "e", "map": "a", "seed": 0, "tracking_time": 1.0, "winner": "evader"})
print("holding", flush=True)
time.sleep(60)
"""


def test_a_second_store_on_a_folder_is_refused_naming_the_holder(tmp_path):
    import os
    import subprocess
    import sys

    holder = subprocess.Popen([sys.executable, "-c", HOLD, str(tmp_path)], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "holding"
        with pytest.raises(InputError, match=rf"in use by another tournament \(pid {holder.pid} on .*running since "
                                             r".*\); two runs into one folder would .* twice\. Wait until"):
            ResultsStore(tmp_path, "h1", IDENTITY)
        with pytest.raises(InputError, match="in use by another tournament"):
            discard(tmp_path)  # --fresh cannot pull the rows from under a running tournament
        assert len(read_rows(tmp_path / RESULTS)) == 1
    finally:
        holder.kill()
        holder.wait()
    # the lock dies with its process: the folder is free at once, and the holder's rows are kept
    with ResultsStore(tmp_path, "h1", IDENTITY) as store:
        assert len(store) == 1
        with pytest.raises(InputError, match=rf"in use by another tournament \(pid {os.getpid()} "):
            ResultsStore(tmp_path, "h1", IDENTITY)  # also within one process
    with ResultsStore(tmp_path, "h1", IDENTITY, fresh=True) as store:  # released on close; fresh discards
        assert len(store) == 0
    assert not (tmp_path / RESULTS).exists() and not (tmp_path / OWNER).exists()


def test_a_run_refused_before_the_holder_wrote_its_record_still_names_it(tmp_path, monkeypatch):
    """The holder takes the lock, then writes its record: a run refused in between once said
    "another process" (seen when two `vistrack tournament` started together). It now waits for
    the record; only a holder that never writes one (within OWNER_WAIT) stays unnamed."""
    import threading

    from filelock import FileLock

    from vistrack.baselines.tournament import store as store_mod

    tmp_path.mkdir(exist_ok=True)
    lock = FileLock(str(tmp_path / store_mod.LOCK), timeout=0)
    lock.acquire()  # a holder between its lock and its record
    record = '{"pid": 4242, "host": "h", "since": "now", "command": "vistrack tournament"}\n'
    late = threading.Timer(0.3, lambda: (tmp_path / OWNER).write_text(record, encoding="utf-8"))
    late.start()
    try:
        with pytest.raises(InputError, match=r"in use by another tournament \(pid 4242 on h, running since now: "):
            discard(tmp_path)
        (tmp_path / OWNER).unlink()
        monkeypatch.setattr(store_mod, "OWNER_WAIT", 0.1)
        with pytest.raises(InputError, match=r"in use by another tournament \(another process\)"):
            discard(tmp_path)
    finally:
        late.cancel()
        lock.release()


def test_a_new_folder_is_locked_at_its_first_row(tmp_path):
    out = tmp_path / "new"
    first, second = ResultsStore(out, "h1", IDENTITY), ResultsStore(out, "h1", IDENTITY)
    first.append(fake_row("p", "e", "a", 0, 1.5, "evader"))
    with pytest.raises(InputError, match="in use by another tournament"):
        second.append(fake_row("p", "e", "a", 0, 1.5, "evader"))
    first.close()
    assert second.append(fake_row("p", "e", "a", 0, 1.5, "evader")) is False  # now it locks, re-reads, skips it
    assert second.append(fake_row("p", "e", "a", 1, 2.0, "pursuer")) is True
    second.close()
    assert [r["seed"] for r in read_rows(out / RESULTS)] == [0, 1]


def test_an_episode_twice_is_refused_by_every_reader(tmp_path):
    with ResultsStore(tmp_path, "h1", IDENTITY) as store:
        for seed in range(3):
            store.append(fake_row("p", "e", "a", seed, 1.0 + seed, "evader"))
    lines = (tmp_path / RESULTS).read_text().splitlines(keepends=True)
    (tmp_path / RESULTS).write_text("".join([*lines, lines[1]]))
    msg = (rf"results file '.*{RESULTS}' line 4 repeats the episode \(pursuer, evader, map, seed\) = "
           r"\('p', 'e', 'a', 1\) of line 2; an episode is never counted twice")
    with pytest.raises(InputError, match=msg):
        read_rows(tmp_path / RESULTS)
    with pytest.raises(InputError, match=msg):
        ResultsStore(tmp_path, "h1", IDENTITY)
    with pytest.raises(InputError, match=r"episode \('a', 'p', 'e', 1\) \(map, pursuer, evader, seed\) twice"):
        leaderboard.matchup_stats([fake_row("p", "e", "a", 1, 1.0, "evader")] * 2)
    (tmp_path / RESULTS).write_text('{"pursuer": "p", "evader": "e", "map": "a"}\n' + lines[0])
    with pytest.raises(InputError, match="line 1 is not an episode row"):
        read_rows(tmp_path / RESULTS)
