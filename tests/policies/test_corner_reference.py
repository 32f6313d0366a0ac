"""The independent corner-game reference (corner_reference*.py) on cases whose answer is known.

First principles only: geometric line of sight against the polar formulas, the reduction of "the whole
reachable set is visible" to one angle against direct sampling of the set, and tracking times that follow
from the rules without the paper (star, hidden, race to S*, a standing pursuer), plus the structure every
correct solver has: bounds that bracket across resolutions, paths that achieve the lower bound, straight
lines that never beat the upper bound, monotonicity in the evader's speed and the U <-> L mirror.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from tests.policies.corner_reference import (
    constraint_angle,
    deadline,
    path_survival_time,
    reference_bounds,
    reference_path,
    reference_time,
)
from tests.policies.corner_reference_geometry import (
    free_polar_angle,
    in_obstacle,
    sees_reachable_set,
    segment_blocked,
)

WEDGES = (math.radians(40), math.pi / 2, math.radians(140))

# Finite cases where the visibility constraint binds before T_c (drawn at random, screened for T* < T_c).
BINDING = [
    (1.0586, 1.3404, (2.6214, 2.9523), (-1.8654, -1.6080)),  # U
    (1.7676, 1.1081, (2.0070, 0.8505), (-1.3157, -0.1487)),  # U
    (2.2030, 1.1624, (-2.8930, -2.6480), (0.8960, 1.4479)),  # L
    (0.8027, 1.3686, (0.0871, -3.6289), (-1.5905, 2.6535)),  # L
]
BINDING_IDS = ["U-a", "U-b", "L-a", "L-b"]


def polar(r: float, psi: float) -> np.ndarray:
    return np.array([r * math.cos(psi), r * math.sin(psi)])


def mirror(theta: float) -> np.ndarray:
    """Reflection across the bisector of the free space (polar angle pi - theta / 2): U <-> L."""
    b = 2.0 * (math.pi - theta / 2.0)
    return np.array([[math.cos(b), math.sin(b)], [math.sin(b), -math.cos(b)]])


def random_free(rng: np.random.Generator, theta: float, n: int, lo: float = 0.0, hi: float | None = None):
    hi = 2.0 * math.pi - theta if hi is None else hi
    r, psi = rng.uniform(0.3, 5.0, n), rng.uniform(lo, hi, n)
    return np.stack([r * np.cos(psi), r * np.sin(psi)], axis=1), psi


@pytest.mark.parametrize("theta", WEDGES, ids=["40deg", "90deg", "140deg"])
def test_segment_visibility_is_the_polar_half_turn_rule(theta):
    rng = np.random.default_rng(0)
    q, psi_q = random_free(rng, theta, 4000)
    p_u, psi_u = random_free(rng, theta, 4000, 0.0, math.pi - theta)
    p_l, psi_l = random_free(rng, theta, 4000, math.pi, 2.0 * math.pi - theta)
    p_s, _ = random_free(rng, theta, 4000, math.pi - theta, math.pi)
    for p, psi_p, hidden in (
        (p_u, psi_u, psi_q > psi_u + math.pi),
        (p_l, psi_l, psi_q < psi_l - math.pi),
    ):
        clear = np.abs(np.abs(psi_q - psi_p) - math.pi) > 1e-6
        np.testing.assert_array_equal(segment_blocked(p, q, theta)[clear], hidden[clear])
    assert not segment_blocked(p_s, q, theta).any()  # S* sees everything
    assert not segment_blocked(np.zeros(2), q, theta).any()  # so does the vertex
    inside = polar(1.0, -theta / 2)
    assert in_obstacle(inside, theta) and not in_obstacle(polar(1.0, 0.0), theta)


@pytest.mark.parametrize("theta", WEDGES, ids=["40deg", "90deg", "140deg"])
def test_reduction_matches_direct_sampling_of_the_reachable_set(theta):
    rng = np.random.default_rng(1)
    checked = 0
    for _ in range(120):
        side = "U" if rng.random() < 0.5 else "L"
        lo, hi = (0.0, math.pi - theta) if side == "U" else (math.pi, 2.0 * math.pi - theta)
        p = random_free(rng, theta, 1, lo, hi)[0][0]
        e0 = random_free(rng, theta, 1)[0][0]
        v_e = rng.uniform(0.3, 1.5)
        t = rng.uniform(0.0, 1.3) * np.hypot(*e0) / v_e
        c = constraint_angle(t, e0, wedge_angle=theta, v_e=v_e, side=side)
        psi_p = float(free_polar_angle(p, theta))
        if abs(psi_p - c) < 2e-3 or abs(t * v_e / np.hypot(*e0) - 1.0) < 1e-3:
            continue  # too close to call for a sampled set
        direct = sees_reachable_set(p, e0, t, wedge_angle=theta, v_e=v_e)
        assert direct == (psi_p >= c if side == "U" else psi_p <= c), (p, e0, t, v_e)
        checked += 1
    assert checked >= 80


def test_disc_poking_through_a_thin_wedge_is_not_reachable():
    """theta < pi/2: the Euclidean disc crosses the wedge, but what lies beyond is farther than v_e t."""
    theta = math.radians(40)
    e0, p = polar(2.0, math.radians(10)), polar(2.0, math.radians(20))
    t = 2.0 * math.sin(math.radians(60))  # disc half-angle 60 deg: spans polar angles -50..70 deg
    assert math.degrees(-theta) > 10 - 60
    assert sees_reachable_set(p, e0, t, wedge_angle=theta, v_e=1.0)
    assert constraint_angle(t, e0, wedge_angle=theta, v_e=1.0, side="U") < 0.0


def test_stationary_pursuer_loses_sight_at_its_deadline():
    """A pursuer that does not move fails when the disc's tangent passes behind O (direct bisection)."""
    theta, v_e = math.pi / 2, 0.8
    p, e0 = polar(2.0, math.radians(30)), polar(3.0, math.radians(200))
    lo, hi = 0.0, np.hypot(*e0) / v_e
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if sees_reachable_set(p, e0, mid, wedge_angle=theta, v_e=v_e) else (lo, mid)
    expected = float(deadline(free_polar_angle(p, theta), e0, wedge_angle=theta, v_e=v_e, side="U"))
    assert lo == pytest.approx(expected, rel=1e-5)
    check = path_survival_time(np.array([0.0, 3.0]), np.stack([p, p]), e0, wedge_angle=theta, v_e=v_e)
    assert check.survival_time == pytest.approx(expected, rel=1e-5) and not check.horizon_reached
    slow = reference_bounds(p, e0, wedge_angle=theta, v_p=1e-4, v_e=v_e, resolution=200)
    assert expected <= slow.lower * (1 + 1e-9) and slow.upper <= expected * (1 + 1e-3)


@pytest.mark.parametrize("theta", WEDGES, ids=["40deg", "90deg", "140deg"])
def test_star_pursuer_wins_and_hidden_evader_is_lost_at_once(theta):
    e0 = polar(2.0, 0.5 * (2.0 * math.pi - theta))
    for psi in (math.pi - theta, math.pi - theta / 2, math.pi):
        assert math.isinf(reference_time(polar(1.5, psi), e0, wedge_angle=theta, v_e=1.0))
    assert math.isinf(reference_time(np.zeros(2), e0, wedge_angle=theta, v_e=1.0))
    p_u, e_hidden = polar(2.0, 0.2 * (math.pi - theta)), polar(2.0, 2.0 * math.pi - theta - 0.05)
    assert reference_bounds(p_u, e_hidden, wedge_angle=theta, v_e=1.0).upper == 0.0
    m = mirror(theta)
    assert reference_bounds(m @ p_u, m @ e_hidden, wedge_angle=theta, v_e=1.0).upper == 0.0


def test_far_slow_evader_is_tracked_forever():
    theta = math.radians(80)
    for psi_p in (0.3, math.pi + 0.4):
        ref = reference_bounds(polar(3.0, psi_p), polar(5.0, 2.0), wedge_angle=theta, v_e=0.3)
        assert math.isinf(ref.lower) and not ref.ambiguous


def race(theta: float, side: str, d: float) -> tuple[np.ndarray, np.ndarray]:
    """Pursuer at distance d from S* along the perpendicular to its edge; evader where c(t) never binds."""
    u = polar(1.0, math.pi - theta)  # S*'s edge facing U
    p = 4.0 * u + d * np.array([u[1], -u[0]])
    e = polar(2.0, 0.5 * float(free_polar_angle(p, theta)))  # psi_e + pi/2 - pi < psi_p: never binds
    return (p, e) if side == "U" else (mirror(theta) @ p, mirror(theta) @ e)


@pytest.mark.parametrize("side", ["U", "L"])
@pytest.mark.parametrize("theta", WEDGES, ids=["40deg", "90deg", "140deg"])
def test_race_to_the_star_region(theta, side):
    """Finite iff v_p R_e / v_e < d, and then T* = R_e / v_e exactly."""
    d, r_e = 1.0, 2.0
    for ratio in (0.9, 1.1):  # d / (v_p R_e / v_e)
        p, e = race(theta, side, d)
        v_e = ratio * r_e / d
        ref = reference_bounds(p, e, wedge_angle=theta, v_e=v_e, resolution=256)
        assert not ref.ambiguous and ref.region == side
        if ratio > 1.0:
            assert ref.lower == pytest.approx(r_e / v_e, rel=1e-12) and ref.upper == ref.lower
        else:
            assert math.isinf(ref.lower)


@pytest.mark.parametrize("side", ["U", "L"])
@pytest.mark.parametrize("ratio", [1.0 - 1e-4, 1.0 + 1e-4])
def test_a_race_decided_by_a_hair_is_flagged_ambiguous(ratio, side):
    p, e = race(math.pi / 2, side, 1.0)
    ref = reference_bounds(p, e, wedge_angle=math.pi / 2, v_e=2.0 * ratio, resolution=256)
    assert ref.ambiguous and ref.region == side
    assert ref.lower <= 1.0 / ratio * (1 + 1e-12)  # never more than T_c when the pursuer may lose the race


@pytest.mark.parametrize("case", BINDING, ids=BINDING_IDS)
def test_bounds_bracket_across_resolutions(case):
    theta, a, p, e = case
    refs = [
        reference_bounds(np.array(p), np.array(e), wedge_angle=theta, v_e=a, resolution=n) for n in (200, 800)
    ]
    for lo in refs:
        for hi in refs:
            assert lo.lower <= hi.upper * (1 + 1e-9)
    coarse, fine = refs
    assert 0.0 < fine.lower < np.hypot(*e) / a and not fine.ambiguous
    assert fine.upper - fine.lower <= coarse.upper - coarse.lower + 1e-9
    assert fine.time == pytest.approx(coarse.time, rel=5e-3)


@pytest.mark.parametrize(
    "case", [*BINDING[::2], (math.radians(100), 0.7, (3.0, 1.0), (-1.0, 2.5))], ids=["U-a", "L-a", "inf"]
)
def test_reference_path_achieves_the_lower_bound(case):
    """The inner set is real: backtracking it gives a path that the direct geometric check accepts."""
    theta, a, p, e = case
    p, e = np.array(p), np.array(e)
    ref = reference_bounds(p, e, wedge_angle=theta, v_e=a, resolution=256, margin=0.0)
    times, pts = reference_path(p, e, wedge_angle=theta, v_e=a, resolution=256)
    np.testing.assert_array_equal(pts[0], p)
    check = path_survival_time(times, pts, e, wedge_angle=theta, v_e=a, v_p=1.0, substeps=1, n=360)
    assert check.speed_ok and check.obstacle_time is None
    if math.isinf(ref.lower):
        assert math.isinf(check.survival_time)
    else:
        assert check.survival_time >= ref.lower * (1 - 1e-9) and check.horizon_reached


def best_straight_line(p, e, theta, a, side, n_heading=720, n_time=3000):
    """Best 'straight line at full speed, then stop and wait' strategy, by brute force via the reduction."""
    tc = float(np.hypot(*e)) / a
    hd = np.linspace(0.0, 2.0 * math.pi, n_heading, endpoint=False)
    t = np.linspace(0.0, tc, n_time)
    x = p[0] + t[None, :] * np.cos(hd)[:, None]
    y = p[1] + t[None, :] * np.sin(hd)[:, None]
    psi = free_polar_angle(np.stack([x, y], axis=-1), theta)
    c = np.array([constraint_angle(s, e, wedge_angle=theta, v_e=a, side=side) for s in t])
    star = (psi >= math.pi - theta) & (psi <= math.pi)
    ok = (psi >= c if side == "U" else psi <= c) | star
    ok &= ~in_obstacle(np.stack([x, y], axis=-1), theta)
    alive = np.logical_and.accumulate(ok, axis=1)
    if (alive & star).any():
        return math.inf
    dl = deadline(psi, e, wedge_angle=theta, v_e=a, side=side)
    return float(np.where(alive, dl, 0.0).max())


@pytest.mark.parametrize("case", BINDING, ids=BINDING_IDS)
def test_straight_lines_never_beat_the_upper_bound(case):
    theta, a, p, e = case
    p, e = np.array(p), np.array(e)
    ref = reference_bounds(p, e, wedge_angle=theta, v_e=a, resolution=512, margin=0.0)
    line = best_straight_line(p, e, theta, a, ref.region)
    assert line <= ref.upper * (1 + 1e-9)
    assert ref.time >= line * (1 - 2e-3)  # and the optimum is never much worse than a straight line


@pytest.mark.parametrize("case", BINDING, ids=BINDING_IDS)
def test_a_faster_evader_never_lengthens_tracking(case):
    theta, a, p, e = case
    refs = [
        reference_bounds(np.array(p), np.array(e), wedge_angle=theta, v_e=a * f, resolution=400)
        for f in (0.9, 1.0, 1.1)
    ]
    for slow, fast in itertools.pairwise(refs):
        assert fast.lower <= slow.upper * (1 + 1e-9)
        assert fast.time <= slow.time * (1 + 1e-3)


@pytest.mark.parametrize("case", BINDING, ids=BINDING_IDS)
def test_mirror_symmetry_between_u_and_l(case):
    theta, a, p, e = case
    m = mirror(theta)
    ref = reference_bounds(np.array(p), np.array(e), wedge_angle=theta, v_e=a, resolution=512)
    img = reference_bounds(m @ np.array(p), m @ np.array(e), wedge_angle=theta, v_e=a, resolution=512)
    assert {ref.region, img.region} == {"U", "L"}
    assert ref.lower <= img.upper * (1 + 1e-9) and img.lower <= ref.upper * (1 + 1e-9)
    assert img.time == pytest.approx(ref.time, rel=1e-3)


def test_path_check_reports_speed_obstacle_and_star():
    theta, e = math.pi / 2, polar(3.0, 2.5)
    fast = path_survival_time(
        np.array([0.0, 0.1]), np.array([[2.0, 1.0], [2.0, 2.0]]), e, wedge_angle=theta, v_e=0.5, v_p=1.0
    )
    assert not fast.speed_ok and fast.max_speed == pytest.approx(10.0)
    through = path_survival_time(
        np.array([0.0, 10.0]), np.array([[2.0, 0.5], [-0.5, -2.0]]), e, wedge_angle=theta, v_e=0.1
    )
    assert through.obstacle_time == 0.0
    to_star = path_survival_time(
        np.array([0.0, 1.5]),
        np.array([[1.0, 1.0], [-0.2, 1.0]]),
        polar(4.0, 0.3),
        wedge_angle=theta,
        v_e=0.3,
        v_p=1.0,
    )
    assert math.isinf(to_star.survival_time) and to_star.speed_ok


def test_bad_input_names_the_argument():
    ok = {"wedge_angle": 1.0, "v_e": 1.0}
    p, e = np.array([1.0, 1.0]), np.array([-1.0, 1.0])
    with pytest.raises(ValueError, match="p0"):
        reference_bounds(np.array([math.nan, 1.0]), e, **ok)
    with pytest.raises(ValueError, match="e0"):
        reference_bounds(p, polar(1.0, -0.5), **ok)  # inside the wedge
    with pytest.raises(ValueError, match="v_e"):
        reference_bounds(p, e, wedge_angle=1.0, v_e=0.0)
    with pytest.raises(ValueError, match="v_p"):
        reference_bounds(p, e, wedge_angle=1.0, v_p=-1.0, v_e=1.0)
    with pytest.raises(ValueError, match="wedge_angle"):
        reference_bounds(p, e, wedge_angle=math.pi, v_e=1.0)
    with pytest.raises(ValueError, match="resolution"):
        reference_bounds(p, e, resolution=10, **ok)
    with pytest.raises(ValueError, match="path_times"):
        path_survival_time(np.array([0.5, 1.0]), np.zeros((2, 2)), e, **ok)
    with pytest.raises(ValueError, match="path_points"):
        path_survival_time(np.array([0.0, 1.0]), np.zeros((3, 2)), e, **ok)
