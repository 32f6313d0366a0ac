"""play_batch(): the episodes of a line-up as one batch equal play()'s, row for row."""

from __future__ import annotations

import pytest

from vistrack.policies.play import play
from vistrack.policies.play_batch import batch_lineup, exact_batch, play_batch
from vistrack.policies.starts import sample_starts

LINEUPS = [("greedy", "random"), ("keep-distance", "waypoints"), ("random", "random")]
ANALYTIC = [("corner", "to-corner"), ("field-time", "tangent")]  # whatever their batched form is today
ENVS = {"pillars": {"map": "pillars", "max_cycles": 150},
        "corner": {"map": "corner", "max_cycles": 120, "v_e": 1.1, "dt": 0.1},
        "office": {"map": "office", "max_cycles": 100, "v_e": 1.3}}
CASES = [(p, e, m) for p, e in LINEUPS for m in ENVS] + [(p, e, "office") for p, e in ANALYTIC]


@pytest.mark.parametrize("pursuer, evader, map_name", CASES, ids=[f"{p}-{e}-{m}" for p, e, m in CASES])
def test_rows_equal_the_scalar_loop(pursuer, evader, map_name):
    env = ENVS[map_name]
    seeds = [3, 1, 4, 1, 5, 9, 2, 6]  # a repeated seed is its own world
    lineup = {"pursuer_0": pursuer, "evader_0": evader}
    for starts in (sample_starts(env, seeds), None):
        scalar = [r.to_row() for r in play(lineup, seeds, env_kwargs=env, starts=starts)]
        batch = [r.to_row() for r in play_batch(lineup, seeds, env_kwargs=env, starts=starts)]
        assert batch == scalar
        assert {r["winner"] for r in scalar} <= {"pursuer", "evader"}


def test_both_outcomes_are_covered():
    env = {"map": "office", "max_cycles": 100, "v_e": 1.3}
    rows = play_batch({"pursuer_0": "greedy", "evader_0": "waypoints"}, list(range(24)), env_kwargs=env)
    assert {r.winner for r in rows} == {"pursuer", "evader"}


def test_exact_batch_forms():
    assert batch_lineup({"pursuer_0": "greedy", "evader_0": "random"}) is not None
    from vistrack.policies import make_batch

    assert exact_batch(make_batch("greedy", "pursuer_0"))
    assert exact_batch(make_batch("max-min-escape", "pursuer_0"))  # policies/batch/maxmin.py
    loop = make_batch("adversary", "evader_0")
    assert not loop.vectorised and not exact_batch(loop)


def test_bad_lineup():
    with pytest.raises(ValueError, match="exactly the env's agents"):
        play_batch({"pursuer_0": "greedy"}, [0], env_kwargs={"map": "pillars"})
    assert play_batch({"pursuer_0": "greedy", "evader_0": "random"}, [], env_kwargs={"map": "pillars"}) == []
