"""The learned-policy report: its tables are the numbers of the episodes it played."""

from __future__ import annotations

import math
import re

import pytest

pytest.importorskip("stable_baselines3")

from vistrack.baselines.reports.learned_report import ReportConfig, ratio_stats, run_report, write  # noqa: E402
from vistrack.policies.play import play
from vistrack.policies.starts import sample_starts  # noqa: E402


def test_ratio_stats_counts_escapes_and_ignores_infinite_t_star():
    st = ratio_stats([1.0, 1.05, 2.0, math.inf, math.nan])
    assert (st["n"], st["escapes"]) == (4, 3)
    assert st["min"] == 1.0 and st["q50"] == 1.05 and st["within_10pct"] == 0.5
    lo, hi = st["escape_ci"]
    assert lo < 0.75 < hi


def test_tiny_report_matches_its_episodes(tmp_path):
    cfg = ReportConfig(stress_evaders=("ppo-evader-corner", "tangent"), stress_episodes=3, pursuers=("greedy",),
                       evaders=("ppo-evader-greedy", "random"), episodes=4, workers=1, other_corners=((60.0, 0.8),),
                       other_evaders=("tangent",), other_episodes=2)
    report = run_report(cfg, tmp_path / "runs")
    assert (tmp_path / "runs" / "results.jsonl").is_file()  # the cross-play ran as a tournament
    assert run_report(cfg, tmp_path / "runs")["matrix"] == report["matrix"]  # resumed: nothing replayed
    page = write(report, tmp_path)
    text = page.read_text()
    for fig in ("figures/learned_escape_ratio.png", "figures/learned_cross_play.png"):
        assert (tmp_path / fig).stat().st_size > 5_000 and f"({fig})" in text
    # recount one cross-play cell by hand, through play() on the same starts
    seeds = list(range(3_000_000, 3_000_004))
    starts = sample_starts({"map": "pillars"}, seeds)
    results = list(play({"pursuer_0": "greedy", "evader_0": "ppo-evader-greedy"}, seeds,
                        env_kwargs={"map": "pillars"}, starts=starts))
    escapes = sum(r.winner == "evader" for r in results)
    (c,) = [c for c in report["matrix"] if c["evader"] == "ppo-evader-greedy"]
    assert c["escapes"] == escapes and c["episodes"] == 4
    row = next(line for line in text.splitlines() if line.startswith("| `greedy` |"))
    assert re.search(rf"\| {100 * escapes / 4:.1f}% \[", row)
    # stress rows: one per evader, with the stress run's violation count
    section = text.split("## 1.", 1)[1].split("## 2.", 1)[0].splitlines()
    for run in report["stress"]:
        line = next(ln for ln in section if ln.startswith(f"| `{run['evader']}` | "))
        assert line.split("|")[2].strip() == str(run["summary"]["violations"])
    assert "Guarantee violations over all evaders: **0**" in text
