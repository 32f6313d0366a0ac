"""`corner.rows.solve_rows` is scalar `solve`, bit for bit, on every row it answers.

The reference is `solve` itself, called row by row (the function whose answers the batched corner
pursuer and tangent evader must reproduce): strategy, T* and the stage-1 target (its
`_target`, canonical frame) are compared exactly, never within a tolerance. The rows it leaves to
`solve` (FALLBACK) must be class 2 or ones `solve` raises on. Starts are drawn in the whole free
space (all regions, near S*'s rays, on l_t, at O, hidden evaders, the evader at O) at several
wedge angles and speed ratios, with hypothesis.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vistrack.policies.corner import solve
from vistrack.policies.corner.geometry import ANGLE_TOL, STRATEGIES
from vistrack.policies.corner.rows import FALLBACK, mirror_points, solve_rows
from vistrack.policies.corner.scalar_kernels import mcos, msin


def free_points(rng: np.random.Generator, n: int, theta: float) -> np.ndarray:
    """n points of the free space (polar angle in [0, 2 pi - theta]), radii over three decades."""
    psi = rng.uniform(0.0, 2 * math.pi - theta, n)
    r = 10.0 ** rng.uniform(-2, 1, n)
    return np.stack([r * np.cos(psi), r * np.sin(psi)], axis=1)


def special_points(theta: float) -> np.ndarray:
    """Boundary cases: O, the edges, S*'s rays (exactly and within ANGLE_TOL), the far edge."""
    angles = [0.0, math.pi - theta, math.pi, math.pi - theta - 0.5 * ANGLE_TOL, math.pi + 0.5 * ANGLE_TOL,
              2 * math.pi - theta, math.pi - theta - 1e-6, math.pi + 1e-6, 0.5 * (math.pi - theta),
              -0.5 * theta]  # the last one inside the obstacle: solve raises
    pts = [(0.0, 0.0)] + [(r * math.cos(a), r * math.sin(a)) for a in angles for r in (0.3, 2.0, 7.5)]
    return np.array(pts)


def check_rows(p: np.ndarray, e: np.ndarray, theta: float, v_p: float, v_e: float) -> dict[str, int]:
    got = solve_rows(p, e, wedge_angle=theta, v_p=v_p, v_e=v_e)
    counts: dict[str, int] = {}
    for i in range(len(p)):
        try:
            ref = solve(p[i], e[i], wedge_angle=theta, v_p=v_p, v_e=v_e)
        except (ValueError, RuntimeError):
            assert got.code[i] == FALLBACK, i  # solve raises: the caller must ask solve (and see it raise)
            counts["raises"] = counts.get("raises", 0) + 1
            continue
        if got.code[i] == FALLBACK:
            assert ref.strategy == "class2", (i, ref.strategy)
            counts["class2"] = counts.get("class2", 0) + 1
            continue
        assert STRATEGIES[got.code[i]] == ref.strategy, (i, p[i], e[i])
        assert got.time[i] == ref.time or (math.isnan(got.time[i]) and math.isnan(ref.time)), i
        np.testing.assert_array_equal(got.target[i], ref._target)
        assert bool(got.mirrored[i]) == (ref._mirror is not None), i
        counts[ref.strategy] = counts.get(ref.strategy, 0) + 1
    return counts


@pytest.mark.parametrize("deg", [20, 60, 90, 135, 170])
@pytest.mark.parametrize("ratio", [0.3, 0.8, 1.0, 1.6])
def test_equals_solve_on_random_starts(deg: float, ratio: float) -> None:
    theta = math.radians(deg)
    rng = np.random.default_rng(deg * 100 + int(ratio * 10))
    n = 300
    counts = check_rows(free_points(rng, n, theta), free_points(rng, n, theta), theta, 1.0, ratio)
    assert sum(counts.values()) == n
    assert counts.get("to_star", 0) + counts.get("class1", 0) > 0  # the straight branches were exercised


@pytest.mark.parametrize("deg", [30, 90, 150])
def test_equals_solve_on_boundary_starts(deg: float) -> None:
    """Every pair of boundary points (O, edges, S*'s rays within and beyond ANGLE_TOL): star, hidden,
    the evader at O (T* = 0), players on the obstacle's boundary."""
    theta = math.radians(deg)
    pts = special_points(theta)
    p, e = np.repeat(pts, len(pts), axis=0), np.tile(pts, (len(pts), 1))
    counts = check_rows(p, e, theta, 1.0, 0.8)
    assert counts.get("star", 0) and counts.get("hidden", 0) and counts.get("to_star", 0) and counts.get("raises", 0)


@settings(max_examples=60, deadline=None)
@given(deg=st.floats(5, 175), ratio=st.floats(0.1, 3.0), v_p=st.floats(0.2, 5.0), seed=st.integers(0, 2**31))
def test_equals_solve_hypothesis(deg: float, ratio: float, v_p: float, seed: int) -> None:
    theta = math.radians(deg)
    rng = np.random.default_rng(seed)
    p, e = free_points(rng, 40, theta), free_points(rng, 40, theta)
    # starts on a common line through O (the pursuer on l_t) and mirrored pairs
    e[:5] = -p[:5] * rng.uniform(0.2, 3.0, (5, 1))
    p[5:10] = mirror_points(p[5:10], theta)
    check_rows(p, e, theta, v_p, ratio * v_p)


def test_rows_do_not_depend_on_their_neighbours() -> None:
    """A row's answer is the same alone and in a call of 500 rows (what lets B worlds share a call)."""
    theta = math.radians(90)
    rng = np.random.default_rng(5)
    p, e = free_points(rng, 500, theta), free_points(rng, 500, theta)
    many = solve_rows(p, e, wedge_angle=theta, v_p=1.0, v_e=0.8)
    for i in range(0, 500, 25):
        one = solve_rows(p[i:i + 1], e[i:i + 1], wedge_angle=theta, v_p=1.0, v_e=0.8)
        assert one.code[0] == many.code[i]
        np.testing.assert_array_equal(one.target[0], many.target[i])
        assert one.time[0] == many.time[i] or (math.isnan(one.time[0]) and math.isnan(many.time[i]))


def test_libm_ufuncs_are_math() -> None:
    """The compiled sin/cos are Python's `math` functions (libm), value for value."""
    x = np.random.default_rng(0).uniform(-20, 20, 5000)
    np.testing.assert_array_equal(msin(x), [math.sin(v) for v in x])
    np.testing.assert_array_equal(mcos(x), [math.cos(v) for v in x])


def test_mirror_points_is_the_matrix_product() -> None:
    from vistrack.policies.corner.geometry import mirror_matrix

    rng = np.random.default_rng(2)
    for deg in (15, 90, 160):
        th = math.radians(deg)
        q = rng.normal(size=(200, 2)) * 5
        np.testing.assert_array_equal(mirror_points(q, th), np.array([mirror_matrix(th) @ v for v in q]))
