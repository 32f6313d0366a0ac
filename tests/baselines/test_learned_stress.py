"""The shipped learned policies under test: the corner pursuer's guarantee holds against them,
and they beat the opponents they were trained against (measured through `play()`)."""

from __future__ import annotations

import pytest

pytest.importorskip("stable_baselines3")

from vistrack.baselines.evaluation.stress import StressConfig, summarise  # noqa: E402
from vistrack.baselines.sb3.shipped import shipped_layouts  # noqa: E402
from vistrack.policies.play import play  # noqa: E402
from vistrack.policies.registry import entries  # noqa: E402

LEARNED_EVADERS = [e.name for e in entries("evader") if e.kind == "learned" and e.name.startswith("ppo-")
                   and shipped_layouts().get(e.name, (1, 1)) == (1, 1)]
"""The one-pursuer learned evaders (a team-trained evader observes a team layout; the stress test is 1 x 1)."""


def stress(**kw) -> dict:
    # the models' own control period (dt 0.05, the env default): a learned policy is only
    # meaningful at the dt it was trained at
    return summarise(StressConfig(**{"horizon_factor": 1.2, **kw})).to_dict()


def test_every_shipped_evader_is_stressed():
    assert {"ppo-evader-corner", "ppo-evader-greedy", "ppo-evader-field-distance",
            "ppo-evader-field-time"} <= set(LEARNED_EVADERS)


@pytest.mark.slow
@pytest.mark.parametrize("evader", LEARNED_EVADERS)
def test_no_violation_against_learned_evaders(evader):
    # the corner-trained evader gets its training game and two others; the rest one game each
    games = [(90.0, 0.8, 120), (60.0, 0.6, 60), (120.0, 1.0, 60)] if evader == "ppo-evader-corner" \
        else [(90.0, 0.8, 40)]
    for wedge, ratio, n in games:
        r = stress(evader=evader, wedge_deg=wedge, speed_ratio=ratio, episodes=n, seed=2000)
        assert r["episodes"] == n and r["solver_errors"] == 0, r
        assert r["violations"] == 0, r
        assert r["early"] == 0, r  # no escape before T*, not even within the 2 dt slack


def test_corner_evader_comes_close_to_t_star():
    """The learned evader escapes from finite-T* starts, some of them within 10% of T*."""
    r = stress(evader="ppo-evader-corner", episodes=30, seed=2000, horizon_factor=2.0)
    assert r["evader_wins"] >= 5, r
    assert r["min_ratio"] is not None and 1.0 <= r["min_ratio"] <= 1.1, r


def test_point_setting_corner_evader_at_its_own_radius():
    """`ppo-evader-corner-point` was trained with agents of radius 0.01 m (its sidecar's env), the
    setting of T*: at that radius, on fresh finite-T* starts (seeds 2000 on, not the corner goal's
    0-299), the guarantee holds against it and it escapes from most starts, some within 5% of T*."""
    from vistrack.baselines.sb3.adapters import read_sidecar
    from vistrack.baselines.sb3.shipped import MODELS_DIR
    from vistrack.envs.params import GameParams

    radius = read_sidecar(MODELS_DIR / "ppo-evader-corner-point.zip")["env_kwargs"]["radius"]
    assert radius == 0.01
    r = stress(evader="ppo-evader-corner-point", game=GameParams(radius=radius), episodes=60, seed=2000,
               horizon_factor=2.0)
    assert r["violations"] == 0 and r["early"] == 0 and r["solver_errors"] == 0, r
    assert r["evader_wins"] >= 40, r   # 46 of 60 when shipped (tangent: 47)
    assert r["min_ratio"] is not None and 1.0 <= r["min_ratio"] <= 1.05, r


def _escape_rate(pursuer: str, evader: str, n: int) -> float:
    results = list(play({"pursuer_0": pursuer, "evader_0": evader}, range(5000, 5000 + n),
                        env_kwargs={"map": "pillars"}))
    return sum(r.winner == "evader" for r in results) / n


@pytest.mark.slow
def test_greedy_trained_evader_beats_greedy_and_random_evader_does_not():
    # the goal is 90% of episodes; 40 fresh seeds (not the training evaluation's)
    learned = _escape_rate("greedy", "ppo-evader-greedy", 40)
    assert learned >= 0.85
    assert learned > _escape_rate("greedy", "random", 40) + 0.3


@pytest.mark.slow
def test_learned_pursuer_tracks_the_scripted_evaders_better_than_the_random_pursuer():
    for evader, margin in (("waypoints", 0.2), ("to-corner", 0.025), ("random", 0.0)):  # 0.025: 1 of 40
        learned, random = _escape_rate("ppo-pursuer-population", evader, 40), _escape_rate("random", evader, 40)
        assert learned + margin <= random + 1e-9, (evader, learned, random)
