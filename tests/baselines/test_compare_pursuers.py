"""scripts/compare_pursuers.py: the store, the reuse of a run played on fewer starts, the table."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.baselines.script_helpers import load_script

pytest.importorskip("stable_baselines3")

ARGS = ["--map", "pillars", "--pursuers", "greedy", "keep-distance", "--evaders", "to-corner", "random"]


def rows(folder: Path) -> dict[tuple[str, str], dict]:
    lines = (folder / "matchups.jsonl").read_text().splitlines()
    return {(r["pursuer"], r["evader"]): r for r in map(json.loads, lines)}


def test_reuse_of_a_shorter_run_gives_the_rows_of_a_full_run(tmp_path, capsys):
    compare = load_script("compare_pursuers")
    short, extended, full = tmp_path / "short", tmp_path / "extended", tmp_path / "full"
    for d in (short, extended, full):
        d.mkdir()
    assert compare.main([*ARGS, "--episodes", "3", "--store", str(short)]) == 0
    assert compare.main([*ARGS, "--episodes", "7", "--store", str(extended), "--reuse", str(short),
                         "--markdown", str(tmp_path / "t.md")]) == 0
    assert compare.main([*ARGS, "--episodes", "7", "--store", str(full)]) == 0
    out = capsys.readouterr().out
    assert "4 matchups played (0 read from --store)" in out and "load average" in out
    got, want, first = rows(extended), rows(full), rows(short)
    assert set(got) == set(want) == {(p, e) for p in ("greedy", "keep-distance") for e in ("to-corner", "random")}
    for key, row in want.items():
        assert got[key]["times"] == row["times"] and got[key]["escaped"] == row["escaped"]
        assert got[key]["seeds"] == [4_000_000, 7] and first[key]["times"] == row["times"][:3]
    # a store found complete is read, not played
    assert compare.main([*ARGS, "--episodes", "7", "--store", str(full)]) == 0
    assert "0 matchups played (4 read from --store)" in capsys.readouterr().out
    table = (tmp_path / "t.md").read_text().splitlines()
    assert table[2] == "| evader | `greedy` | `keep-distance` |"
    assert sum(line.startswith("| `to-corner` |") or line.startswith("| `random` |") for line in table) == 2
    assert table[-1].startswith("| `keep-distance` |") and "intervals" in table[-1]
    assert "paired bootstrap" in table[-4] and table[-1].endswith("] |")  # the worst-case gap and its interval


def test_reuse_of_other_seeds_is_one_line_naming_the_file(tmp_path, capsys):
    compare = load_script("compare_pursuers")
    (tmp_path / "matchups.jsonl").write_text(json.dumps({"pursuer": "greedy", "evader": "random",
                                                         "seeds": [4_000_000, 9], "times": [1.0] * 9,
                                                         "escaped": [True] * 9}) + "\n")
    with pytest.raises(SystemExit) as exc:
        compare.main([*ARGS, "--episodes", "5", "--reuse", str(tmp_path)])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert "matchups.jsonl: line 1" in err and "[4000000, 9]" in err
    with pytest.raises(SystemExit):
        compare.main([*ARGS, "--episodes", "5", "--reuse", str(tmp_path / "nowhere")])
    assert "no such file" in capsys.readouterr().err


def test_worst_case_gap_interval_matches_the_normal_theory_and_redoes_the_min():
    """One evader each: the bootstrap interval of a paired difference of means is the normal one,
    ±1.96 sd(a - b) / sqrt(n); with two evaders the worst one is chosen in every resample."""
    import numpy as np

    from vistrack.baselines.sb3.population_eval import worst_case_gap

    rng = np.random.default_rng(5)
    n = 3000
    shared = rng.normal(0, 10, n)  # the starts' own difficulty, common to both pursuers
    a, b = 17 + shared + rng.normal(0, 4, n), 15 + shared + rng.normal(0, 4, n)
    gap, lo, hi = worst_case_gap({"e": a}, {"e": b}, resamples=3000, seed=1)
    half = 1.96 * np.std(a - b, ddof=1) / np.sqrt(n)
    assert gap == pytest.approx(a.mean() - b.mean())
    assert (hi - lo) / 2 == pytest.approx(half, rel=0.1) and lo < gap < hi
    # two evaders with equal means: the min over them is biased low, the interval shows it
    c = 17 + shared + rng.normal(0, 4, n)
    gap2, lo2, hi2 = worst_case_gap({"e": a, "f": c}, {"e": b}, resamples=2000, seed=1)
    assert gap2 == pytest.approx(min(a.mean(), c.mean()) - b.mean()) and lo2 < lo
    with pytest.raises(ValueError, match="not paired"):
        worst_case_gap({"e": a}, {"e": b[:-1]})
