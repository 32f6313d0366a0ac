"""The paper's literal class-2 rule, `solve(..., class2="paper")`, beside the default exit search.

The paper (§III, class 2) takes the largest feasible switching time T1 and rides l_t until the
angular speeds part. Its paths are feasible, so they are checked like every claim (dense
independent check); the default rule includes riding to the end among its candidates, so it is
never worse; the grid solver's paper mode agrees with the scalar one.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.policies.corner_dense_check import check_claim
from tests.policies.corner_reference import reference_bounds
from vistrack.policies.corner import solve, solve_grid
from vistrack.policies.corner.sampling import random_game


def class2_sample(seed: int, n: int):
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        theta, ratio, ps, es = random_game(rng, 200)
        g = solve_grid(ps, es, wedge_angle=theta, v_e=ratio, class2="paper")
        idx = np.nonzero(g.strategy == "class2")[0][:3]
        out.extend((ps[i], es[i], theta, ratio, g.time[i]) for i in idx)
    return out[:n]


def test_paper_rule_is_feasible_never_better_and_the_grid_agrees():
    lost = 0
    for p, e, theta, ratio, grid_time in class2_sample(11, 30):
        paper = solve(p, e, wedge_angle=theta, v_e=ratio, class2="paper")
        best = solve(p, e, wedge_angle=theta, v_e=ratio)
        assert paper.strategy == "class2" and math.isnan(paper.exit_time)  # rides l_t to its end
        check_claim(paper, e, theta, ratio)
        assert best.time >= paper.time * (1 - 1e-9)
        if math.isfinite(paper.time):
            lost += 1
            assert grid_time == pytest.approx(paper.time, rel=1e-5)
        else:
            assert math.isinf(grid_time)
    assert lost >= 3  # the sample reaches rides that end in a loss


def test_paper_ride_is_beaten_by_a_feasible_path():
    """Where the paper's stage 2 (ride until failure) is not optimal: the reference's *lower* bound,
    achieved by an actual path, exceeds the paper's time; the default exit matches the reference."""
    p, e, theta, a = np.array([3.10183267, 2.49136924]), np.array([-3.15334325, -2.08542111]), 0.83927370, 0.91347361
    s = solve(p, e, wedge_angle=theta, v_e=a)
    paper = solve(p, e, wedge_angle=theta, v_e=a, class2="paper")
    ref = reference_bounds(p, e, wedge_angle=theta, v_e=a, resolution=768)
    assert s.strategy == paper.strategy == "class2" and math.isfinite(s.exit_time)
    assert paper.switch_time == pytest.approx(s.switch_time)  # same stage 1, different stage 2
    assert paper.time < ref.lower * (1 - 0.01)  # at least 1% worse than a path the reference found
    assert ref.lower * (1 - 0.01) <= s.time <= ref.upper * (1 + 0.01)


def test_unknown_class2_mode_is_refused():
    for fn in (solve, solve_grid):
        with pytest.raises(ValueError, match="class2"):
            fn(np.array([1.0, 1.0]), np.array([-1.0, 1.0]), wedge_angle=math.pi / 2, v_e=0.8, class2="ride")
