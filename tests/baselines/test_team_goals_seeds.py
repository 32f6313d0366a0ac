"""scripts/team_goals.py's seed ranges: a matchup extended to more starts is pooled by seed, a look
can be reported alone, and paired differences use the seeds both sides played."""

from __future__ import annotations

import numpy as np

from tests.baselines.script_helpers import load_script

goals = load_script("team_goals")


def row(lineup: str, first: int, values: list[float], evader: str = "team-split") -> dict:
    row = {"setting": "pillars 2x1", "pursuers": lineup, "evader": evader, "episodes": len(values),
           "horizon": 30.0, "tracked": list(values), "first_loss": list(values),
           "still": [float(v >= 30.0) for v in values], "pursuer_cpu_s": 1.0, "decisions": 10, "wall_s": 2.0}
    if first:
        row["first_seed"] = first
    return row


def test_rows_of_one_matchup_are_pooled_by_seed_and_a_replayed_seed_counts_once():
    rows = [row("team-mpc", 3, [30.0, 5.0]), row("team-mpc", 0, [1.0, 2.0, 30.0]),   # seeds 3..4, then 0..2
            row("team-mpc", 2, [99.0, 99.0])]                                          # a replay of seeds 2..3
    (got,) = goals.pooled(rows)
    assert got["seeds"] == [0, 1, 2, 3, 4] and got["episodes"] == 5
    assert got["tracked"] == [1.0, 2.0, 30.0, 30.0, 5.0]        # seeds 2 and 3 keep their first stored values
    assert got["still"] == [0.0, 0.0, 1.0, 1.0, 0.0]
    assert got["decisions"] == 30 and got["pursuer_cpu_s"] == 3.0
    assert goals.seeds_label(got["seeds"]) == "0..4"
    assert goals.seeds_label([0, 1, 5, 6, 7]) == "0..1, 5..7"


def test_a_look_is_reported_alone_and_the_default_rows_are_seeds_from_zero():
    rows = [row("team-mpc", 0, [10.0, 20.0]), row("team-mpc", 2, [30.0, 30.0])]
    assert goals.seed_range(rows[0]) == (0, 2) and goals.seed_range(rows[1]) == (2, 4)
    (first,) = goals.pooled(rows, (0, 2))
    assert first["seeds"] == [0, 1] and first["tracked"] == [10.0, 20.0]
    text = goals.report(rows, (2, 4))
    assert "seeds 2..3" in text and "30.00 [" in text
    assert "4 episodes per matchup, seeds 0..3" in goals.report(rows)


def test_paired_differences_use_the_common_seeds():
    rows = [row("team-mpc", 0, [30.0, 10.0, 30.0, 30.0]), row("field-time x2", 0, [30.0, 5.0]),
            row("field-time x2", 3, [20.0])]                                   # seeds 0, 1 and 3 only
    pooled = {r["pursuers"]: r for r in goals.pooled(rows)}
    a, b = goals.common_starts(pooled["team-mpc"], pooled["field-time x2"])
    assert a["seeds"] == b["seeds"] == [0, 1, 3]
    assert a["tracked"] == [30.0, 10.0, 30.0] and b["tracked"] == [30.0, 5.0, 20.0]
    text = "\n".join(goals.paired(goals.pooled(rows)))
    mean = np.mean([0.0, 5.0, 10.0])
    assert f"| `team-split` | {mean:+.2f} [" in text
