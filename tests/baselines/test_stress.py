"""The stress test: the corner pursuer's guarantee T* holds against every built-in evader.

Large dt (0.25 s) and a short horizon keep the sweep affordable; the guarantee is checked at
that dt (violation: LOS broken before T* - 2 dt) and, stricter, no escape before T* at all.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from vistrack.baselines.cli import main
from vistrack.baselines.evaluation.stress import StressConfig, run_stress, summarise
from vistrack.envs.params import GameParams
from vistrack.policies.registry import entries

EVADERS = [e.name for e in entries("evader") if e.kind != "learned"]
# (wedge deg, speed ratio, starts, episodes): 500 starts per evader over six corner games: finite
# T* (where escapes happen), the env's own starts, T* = inf only (any escape is a violation), and
# class 2 (the ride on l_t and its exit: ~1-2% of env starts, so drawn on purpose; small wedge,
# faster evader)
SWEEP = [(90.0, 0.8, "finite", 124), (45.0, 0.5, "finite", 104), (135.0, 1.2, "finite", 100),
         (60.0, 1.0, "env", 80), (120.0, 1.2, "infinite", 80), (50.0, 1.3, "class2", 12)]


def summary(**kw) -> dict:
    return summarise(StressConfig(**{"game": GameParams(dt=0.25), "horizon_factor": 1.2, **kw})).to_dict()


@pytest.mark.slow
@pytest.mark.parametrize("evader", EVADERS)
def test_no_violation_over_500_starts(evader):
    total = 0
    for wedge, ratio, starts, n in SWEEP:
        r = summary(evader=evader, wedge_deg=wedge, speed_ratio=ratio, starts=starts, episodes=n, seed=1000)
        assert r["violations"] == 0, r
        assert r["early"] == 0, r  # not even within the 2 dt slack
        assert r["solver_errors"] == 0, r
        total += r["episodes"]
    assert total >= 500


def test_adversary_predicts_the_corner_pursuer_exactly():
    """The white-box adversary's prediction of the pursuer's next position is the real one."""
    from vistrack.policies.adversary import AdversaryEvader
    from vistrack.policies.play import play

    cfg = StressConfig(evader="adversary", wedge_deg=50.0, speed_ratio=1.3, starts="class2", episodes=1, seed=3,
                       game=GameParams(dt=0.1))
    start = next(run_stress(cfg)).start
    adv = AdversaryEvader("evader_0")
    (r,) = play({"pursuer_0": "corner", "evader_0": adv}, [3], env_kwargs={**cfg.env_kwargs(), "max_cycles": 40},
                starts={3: start}, record=True)
    actual = r.trajectory["pursuer_0"][1:]
    predicted = np.array([q for _, q in adv.predictions])[:len(actual)]
    assert len(predicted) >= 5
    np.testing.assert_allclose(predicted, actual, atol=1e-9)
    assert adv.min_drop <= 1e-6  # T* never fell faster than the clock: the pursuer kept its plan's promise


def test_tangent_evader_attains_the_bound():
    """The best response escapes at T* (up to a step) from some start: the bound is tight."""
    r = summary(evader="tangent", wedge_deg=90.0, speed_ratio=0.8, episodes=40, seed=0)
    assert r["violations"] == 0 and r["early"] == 0
    assert r["min_ratio"] is not None and r["min_ratio"] < 1.1


def test_a_weak_pursuer_shows_violations():
    """The harness can fail: the greedy pursuer loses LOS before T* against the best response."""
    r = summary(evader="tangent", pursuer="greedy", wedge_deg=90.0, speed_ratio=0.8, episodes=40, seed=0)
    assert r["violations"] > 0


def test_violations_without_screening_come_from_the_walls():
    """Keeping starts whose optimal plan runs into the arena walls (outside the corner game's
    unbounded plane) does produce violations; every one of them is such a start."""
    cfg = StressConfig(evader="tangent", wedge_deg=90.0, speed_ratio=0.8, episodes=80, seed=0,
                       game=GameParams(dt=0.25), horizon_factor=1.2, realisable_only=False)
    eps = list(run_stress(cfg))
    bad = [ep for ep in eps if ep.early]
    assert bad, "expected some early escapes from starts whose plan leaves the arena"
    assert all(ep.unrealisable == 1 for ep in bad)


def test_cli_json(capsys):
    rc = main(["stress", "--map", "corner", "--wedge-deg", "90", "--speed-ratio", "0.8", "--evader", "tangent",
               "--episodes", "5", "--dt", "0.25", "--json", "--no-progress"])
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("episodes", "violations", "min_ratio", "median_ratio", "pursuer_wins"):
        assert key in out
    assert out["episodes"] == 5 and out["violations"] == 0
    assert out["batch"] is True and 0 < out["wall_s"] < 600  # the run's wall time is reported


@pytest.mark.parametrize("argv, match", [
    (["--wedge-deg", "200"], "wedge_deg"),
    (["--speed-ratio", "0"], "speed_ratio"),
    (["--evader", "nope"], "unknown evader policy 'nope'"),
    (["--episodes", "0"], "episodes"),
], ids=["wedge", "ratio", "evader", "episodes"])
def test_cli_bad_input(argv, match, capsys):
    assert main(["stress", "--no-progress", *argv]) == 2
    assert match in capsys.readouterr().err
