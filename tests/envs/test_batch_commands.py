"""The batch's action -> command kernel (`vistrack.envs.batch.commands`) against the scalar env's
`clip_command`, row by row, bit for bit, on hostile actions (huge, tiny, subnormal, float16/32/64,
ints, bools, one (2,) action for every world), and its errors (the first acting world whose
action is not finite; frozen rows neither checked nor moved)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vistrack.envs.batch.commands import commands
from vistrack.envs.tracking import clip_command

AGENTS = ["pursuer_0", "evader_0"]
SPEEDS = np.array([1.0, 0.8])
VALUES = st.one_of(st.floats(-1e308, 1e308, allow_nan=False), st.sampled_from([0.0, -0.0, 5e-324, 1e-300, 1.0,
                                                                                 -1.0, 0.7071067811865476]))


def scalar(x: np.ndarray, speed: float) -> tuple[float, float]:
    return clip_command(float(x[0]), float(x[1]), speed)


@settings(max_examples=60, deadline=None)
@given(rows=st.lists(st.tuples(VALUES, VALUES), min_size=1, max_size=9),
       dtype=st.sampled_from([np.float64, np.float32, np.float16]), data=st.data())
def test_commands_equal_the_scalar_clip_row_by_row(rows, dtype, data):
    b = len(rows)
    with np.errstate(over="ignore"):
        x = np.array(rows, dtype=np.float64).astype(dtype)
    x[~np.isfinite(x)] = 1.0  # float16/32 overflow to inf: those are errors, tested below
    active = np.array(data.draw(st.lists(st.booleans(), min_size=b, max_size=b)))
    cmd = commands({"pursuer_0": x, "evader_0": x[::-1]}, AGENTS, SPEEDS, active)
    for w in range(b):
        for k, xa in enumerate((x, x[::-1])):
            want = scalar(xa[w], SPEEDS[k]) if active[w] else (0.0, 0.0)
            assert cmd[w, k].tolist() == list(want), (w, k, xa[w])


def test_ints_bools_and_one_action_for_every_world():
    b = 4
    active = np.ones(b, dtype=bool)
    cmd = commands({"pursuer_0": np.array([3, 4]), "evader_0": [[True, False]] * b}, AGENTS, SPEEDS, active)
    assert cmd[:, 0].tolist() == [list(clip_command(3.0, 4.0, 1.0))] * b
    assert cmd[:, 1].tolist() == [list(clip_command(1.0, 0.0, 0.8))] * b


def test_errors_name_the_first_acting_world():
    x = np.zeros((5, 2), dtype=np.float32)
    x[1] = (np.nan, 0.0)           # a frozen world: not checked
    x[3] = (0.0, np.inf)
    x[4] = (np.nan, np.nan)
    active = np.array([True, False, True, True, True])
    with pytest.raises(ValueError, match=r"action for evader_0 in world 3 is not finite: \[0.0, inf\]"):
        commands({"pursuer_0": np.zeros((5, 2)), "evader_0": x}, AGENTS, SPEEDS, active)
    with pytest.raises(ValueError, match="too large for a float64"):
        commands({"pursuer_0": [[10 ** 400, 0]] * 5, "evader_0": x}, AGENTS, SPEEDS, active)
    with pytest.raises(ValueError, match=r"must have shape \(5, 2\)"):
        commands({"pursuer_0": np.zeros((5, 3)), "evader_0": x}, AGENTS, SPEEDS, active)
    with pytest.raises(ValueError, match="array of numbers"):
        commands({"pursuer_0": "left", "evader_0": x}, AGENTS, SPEEDS, active)
