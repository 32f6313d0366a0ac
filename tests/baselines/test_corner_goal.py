"""scripts/corner_goal.py: #12's corner goal, its radius option and the rule that ships a retrained corner evader."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from tests.baselines.script_helpers import load_script

goal = load_script("corner_goal")


def _row(escapes: int, median: float, violations: int = 0) -> dict:
    return {"escapes": escapes, "median_ratio": median, "violations": violations}


@pytest.mark.parametrize("new, old, better", [
    (_row(210, 1.080), _row(206, 1.088), True),       # better on both
    (_row(206, 1.080), _row(206, 1.088), True),       # level on escapes, better median
    (_row(207, 1.088), _row(206, 1.088), True),       # one more escape, same median
    (_row(206, 1.088), _row(206, 1.088), False),      # level on everything: not better
    (_row(215, 1.090), _row(206, 1.088), False),      # more escapes but a larger median
    (_row(200, 1.060), _row(206, 1.088), False),      # a better median but fewer escapes
    (_row(210, 1.080, 1), _row(206, 1.088), False),   # a guarantee violation the old one did not have
    (_row(0, math.inf), _row(206, 1.088), False),     # no escape at all
])
def test_better_on_goal_is_no_worse_on_every_measure_and_better_on_one(new, old, better):
    assert goal.better_on_goal(new, old) is better


def test_measure_plays_the_goal_setting_at_the_given_radius_and_folds_the_episodes(monkeypatch):
    from vistrack.baselines.evaluation import stress

    seen = []
    rng = np.random.default_rng(0)
    escapes = [1.0 + rng.uniform(0, 0.3) if i % 3 else math.inf for i in range(30)]

    def fake_run_stress(cfg):
        seen.append(cfg)
        for i, e in enumerate(escapes):
            yield SimpleNamespace(violation=(i == 4), escape_time=5.0 * e, ratio=e)

    monkeypatch.setattr(stress, "run_stress", fake_run_stress)
    row = goal.measure("tangent", episodes=30, seed=7, progress=False, radius=0.01)
    cfg = seen[0]
    assert (cfg.game.radius, cfg.starts, cfg.wedge_deg, cfg.speed_ratio, cfg.seed, cfg.episodes) == \
        (0.01, "finite", 90.0, 0.8, 7, 30)
    finite = sorted(e for e in escapes if math.isfinite(e))
    assert row["escapes"] == len(finite) == 20 and row["violations"] == 1 and row["radius"] == 0.01
    assert row["median_ratio"] == pytest.approx((finite[9] + finite[10]) / 2)  # 20 values: the middle two
    assert row["within_goal"] == pytest.approx(sum(e <= 1.05 for e in finite) / 30)
    assert row["escapes_ci"][0] < 20 / 30 < row["escapes_ci"][1]
    goal.measure("tangent", episodes=30, progress=False)
    assert seen[1].game.radius == 0.1  # the game's default when no radius is given


@pytest.mark.parametrize("argv, match", [
    (["--radius", "-1"], "--radius: radius must be"),
    (["--evaders", "nobody"], "unknown evader policy 'nobody'"),
    (["--evaders", "tangent@x"], "after '@' must be a positive integer"),
])
def test_bad_input_is_one_line(argv, match, capsys):
    assert goal.main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert match in err and len(err.splitlines()) == 1


def test_verdict_needs_peers_for_the_escapes_and_names_each_check():
    me = {**_row(262, 1.040), "evader": "learner"}
    peers = [{**_row(259, 1.019), "evader": "tangent"}, {**_row(254, 1.021), "evader": "adversary"}]
    assert goal.verdict([me, *peers]).startswith("goal MET for learner")
    short = {**_row(258, 1.040), "evader": "learner"}
    text = goal.verdict([short, *peers])
    assert text.startswith("goal NOT met") and "escapes 258 >= tangent's 259: False" in text
    assert goal.verdict([{**_row(262, 1.060), "evader": "learner"}, *peers]).startswith("goal NOT met")
    alone = goal.verdict([me])  # no peers: the escapes cannot be judged, so neither can the goal
    assert alone.startswith("goal not judged for learner") and "MET" not in alone
