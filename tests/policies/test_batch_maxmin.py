"""The vectorised max-min-escape pursuer is the scalar one, world by world, bit for bit: actions on
the same states every step (with auto-resets), and whole played episodes (`play_batch` == `play`)."""

from __future__ import annotations

import numpy as np
import pytest

from tests.policies.batch_helpers import play_side_by_side, scalar_actions
from vistrack.envs.batch import BatchTrackingEnv
from vistrack.policies import make_batch
from vistrack.policies.batch.maxmin import BatchMaxMinEscape
from vistrack.policies.play import play
from vistrack.policies.play_batch import exact_batch, play_batch
from vistrack.policies.starts import sample_starts

ENVS = {"pillars": {"map": "pillars", "max_cycles": 60},
        "office": {"map": "office", "max_cycles": 60, "v_e": 1.2},
        "corner": {"map": "corner", "max_cycles": 60},
        "random": {"map": "random", "map_seed": 2, "max_cycles": 60}}


def test_it_is_the_exact_vectorised_form() -> None:
    pol = make_batch("max-min-escape", "pursuer_0")
    assert isinstance(pol, BatchMaxMinEscape) and exact_batch(pol)


@pytest.mark.parametrize("map_name", sorted(ENVS))
@pytest.mark.parametrize("evader", ["to-corner", "random"])
def test_actions_equal_the_scalar_policy_every_step(map_name: str, evader: str) -> None:
    counts = play_side_by_side({"pursuer_0": "max-min-escape", "evader_0": evader}, ENVS[map_name], 6, 7, 90)
    assert counts["episodes_ended"] > 0  # the auto-resets are covered too


def test_headings_parameter_and_the_big_indexed_map() -> None:
    env = BatchTrackingEnv(3, map="random", map_seed=3, n_obstacles=500, n_rays=8)
    env.reset(seed=4)
    state = env.world_state()
    for kwargs in ({}, {"n_headings": 5}):
        got = make_batch("max-min-escape", "pursuer_0", **kwargs).act(None, state)
        want = scalar_actions("max-min-escape", "pursuer_0", [None] * 3, state, [0, 1, 2], **kwargs)
        np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize("map_name", ["pillars", "office"])
def test_played_episodes_equal_the_scalar_path(map_name: str) -> None:
    env = {**ENVS[map_name], "max_cycles": 300}
    seeds = list(range(10))
    starts = sample_starts(env, seeds)
    winners = set()
    for evader in ("to-corner", "random"):
        lineup = {"pursuer_0": "max-min-escape", "evader_0": evader}
        scalar = [r.to_row() for r in play(lineup, seeds, env_kwargs=env, starts=starts)]
        assert [r.to_row() for r in play_batch(lineup, seeds, env_kwargs=env, starts=starts)] == scalar
        winners |= {r["winner"] for r in scalar}
    assert winners == {"pursuer", "evader"}
