"""The corner solver: input checking, frames, grid vs scalar, and claimed trajectories.

The claimed trajectory is checked with shapely (an independent geometry kernel): at sampled
times the pursuer must see every sampled point of the evader's reachable disc in free space.
Optimality against an independent numerical solver is in test_corner_optimality.py.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from vistrack.policies.corner import STRATEGIES, Corner, solve, solve_grid

RIGHT = math.pi / 2


def wedge_polygon(theta: float, size: float = 1e3) -> shapely.Polygon:
    return shapely.Polygon([(0, 0), (size * math.cos(-theta), size * math.sin(-theta)), (size, 0)])


def random_point(rng: np.random.Generator, theta: float, rmin=0.5, rmax=5.0) -> np.ndarray:
    r, psi = rng.uniform(rmin, rmax), rng.uniform(0, 2 * math.pi - theta)
    return np.array([r * math.cos(psi), r * math.sin(psi)])


def disc_visible(p: np.ndarray, e0: np.ndarray, radius: float, wedge: shapely.Polygon) -> bool:
    """Every sampled point of the disc (boundary and interior rings) in free space is visible from p."""
    pts = [e0]
    for frac in (0.5, 1.0):
        ang = np.linspace(0, 2 * math.pi, 181)
        pts.extend(e0 + frac * radius * np.stack([np.cos(ang), np.sin(ang)], axis=1))
    pts = np.array(pts)
    inside = shapely.contains_xy(wedge, pts[:, 0], pts[:, 1])
    segs = shapely.linestrings([[p, q] for q in pts[~inside]])
    # A sight line may touch the obstacle boundary (graze the vertex) but not cross its interior.
    crossing = shapely.crosses(segs, wedge) | shapely.within(segs, wedge)
    inter = shapely.intersection(segs, wedge)
    return not bool(np.any(crossing & (shapely.length(inter) > 1e-9)))


@pytest.mark.parametrize(("kwargs", "culprit"), [
    ({"pursuer": (np.nan, 1.0)}, "pursuer"),
    ({"evader": (1.0, np.inf)}, "evader"),
    ({"pursuer": (1.0, -0.5)}, "pursuer"),  # inside the right-angle wedge
    ({"evader": (0.5, -2.0)}, "evader"),
    ({"v_p": 0.0}, "v_p"),
    ({"v_e": -1.0}, "v_e"),
    ({"v_e": math.nan}, "v_e"),
    ({"wedge_angle": math.pi}, "wedge_angle"),
    ({"wedge_angle": 0.0}, "wedge_angle"),
    ({"pursuer": (1.0, 2.0, 3.0)}, "pursuer"),
], ids=["nan-pursuer", "inf-evader", "pursuer-in-obstacle", "evader-in-obstacle", "zero-vp", "negative-ve",
        "nan-ve", "wedge-pi", "wedge-zero", "bad-shape"])
def test_bad_input_names_the_argument(kwargs, culprit):
    args = {"pursuer": (2.0, 1.0), "evader": (-1.0, 2.0), "wedge_angle": RIGHT, "v_p": 1.0, "v_e": 0.8}
    args.update(kwargs)
    with pytest.raises(ValueError, match=culprit):
        solve(args.pop("pursuer"), args.pop("evader"), **args)


def test_grid_bad_input_names_the_row():
    pts = np.array([[1.0, 1.0], [np.nan, 2.0]])
    with pytest.raises(ValueError, match=r"pursuers\[1\]"):
        solve_grid(pts, np.array([-1.0, 1.0]), wedge_angle=RIGHT, v_e=0.5)


def test_simple_cases():
    # In S*: infinite, heading towards the corner.
    s = solve((-2.0, 0.5), (3.0, 1.0), wedge_angle=RIGHT, v_e=1.0)
    assert s.strategy == "star" and s.time == math.inf
    np.testing.assert_allclose(s.heading, -np.array([-2.0, 0.5]) / math.hypot(2.0, 0.5))
    # Evader behind the corner from a pursuer in U: hidden, time 0.
    s = solve((2.0, 0.2), (-0.1, -3.0), wedge_angle=RIGHT, v_e=1.0)
    assert s.strategy == "hidden" and s.time == 0.0
    # A slow, far evader: the pursuer walks into S*.
    s = solve((1.0, 1.0), (-3.0, -0.2), wedge_angle=RIGHT, v_e=0.1)
    assert s.time == math.inf and s.strategy == "to_star"


def test_collinear_start_is_continuous():
    # Pursuer, O and evader exactly collinear: the pursuer starts on l_t (T1 = 0). T* is the limit
    # of the visible side, not an error.
    p = np.array([-2.9899497487437183] * 2)
    exact = solve(p, (1.5, 1.5), wedge_angle=RIGHT, v_e=0.5)
    near = solve(p + [0.0, 1e-7], (1.5, 1.5), wedge_angle=RIGHT, v_e=0.5)
    assert exact.strategy == near.strategy == "class2"
    assert exact.switch_time == 0.0
    assert exact.time == pytest.approx(near.time, rel=1e-4)
    grid = solve_grid(p, np.array([1.5, 1.5]), wedge_angle=RIGHT, v_e=0.5)
    assert grid.time[0] == pytest.approx(exact.time, rel=1e-5)


def test_race_lost_time_is_evader_time_to_corner():
    # Pursuer far out on the +x edge side, evader below it in angle: c(t) never binds; S* is
    # at distance 10 sin(pi/2 - 0.05) ~ 10 but the evader reaches the corner after 1 s.
    p = 10 * np.array([math.cos(0.05), math.sin(0.05)])
    e = np.array([1.0, 0.01])
    s = solve(p, e, wedge_angle=RIGHT, v_e=1.0)
    assert s.strategy == "to_star"
    assert s.time == pytest.approx(math.hypot(*e), rel=1e-12)


@settings(max_examples=60, deadline=None)
@given(x=st.floats(-5, 5), y=st.floats(-5, 5), phi=st.floats(-math.pi, math.pi), theta=st.floats(0.3, 2.8),
       mirror=st.booleans())
def test_corner_frame_round_trip(x, y, phi, theta, mirror):
    e0 = np.array([math.cos(phi), math.sin(phi)])
    e1 = np.array([math.cos(phi - theta), math.sin(phi - theta)])
    c = Corner(np.array([x, y]), e0, e1)
    assert c.wedge_angle == pytest.approx(theta)
    pts = np.array([[1.0, 2.0], [-3.0, 0.5]])
    np.testing.assert_allclose(c.to_world(c.to_local(pts)), pts, atol=1e-9)
    np.testing.assert_allclose(c.to_local(c.vertex + e0), [1.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(c.to_local(c.vertex + e1), [math.cos(-theta), math.sin(-theta)], atol=1e-9)
    np.testing.assert_allclose(c.vec_to_world(c.vec_to_local(pts)), pts, atol=1e-9)


@pytest.mark.parametrize("reverse", [False, True], ids=["ccw", "cw"])
def test_corner_from_polygon(reverse):
    square = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]])
    poly = square[::-1] if reverse else square
    i = int(np.nonzero((poly == [2.0, 0.0]).all(axis=1))[0][0])
    c = Corner.from_polygon(poly, i)
    assert c.wedge_angle == pytest.approx(RIGHT)
    # The square's interior maps into the solver's obstacle wedge (polar angle in (-theta, 0)).
    local = c.to_local(np.array([1.0, 1.0]))
    assert -RIGHT < math.atan2(local[1], local[0]) < 0
    concave = np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [2.0, 1.0], [0.0, 4.0]])
    with pytest.raises(ValueError, match="not convex"):
        Corner.from_polygon(concave, 3)


@pytest.mark.parametrize("seed", range(6))
def test_grid_agrees_with_solve_cell_by_cell(seed):
    rng = np.random.default_rng(seed)
    theta = rng.uniform(math.radians(30), math.radians(150))
    v_e = rng.uniform(0.3, 1.5)
    pursuers = np.array([random_point(rng, theta) for _ in range(150)])
    evaders = np.array([random_point(rng, theta) for _ in range(150)])
    grid = solve_grid(pursuers, evaders, wedge_angle=theta, v_e=v_e)
    for i in range(len(pursuers)):
        s = solve(pursuers[i], evaders[i], wedge_angle=theta, v_e=v_e)
        assert grid.strategy[i] == s.strategy, i
        if math.isfinite(s.time):
            # class 2's exit search differs (golden section vs a 3-round zoom): agree to 1e-5
            rel = 1e-5 if s.strategy == "class2" else 1e-9
            assert grid.time[i] == pytest.approx(s.time, rel=rel, abs=1e-9)
        else:
            assert grid.time[i] == math.inf
        np.testing.assert_allclose(grid.heading[i], s.heading, atol=1e-6)
        if s.strategy == "class2":
            assert grid.switch_time[i] == pytest.approx(s.switch_time, rel=1e-6)


def test_grid_single_evader_and_obstacle_cells():
    pursuers = np.array([[1.0, 1.0], [1.0, -1.0], [-1.0, 1.0]])
    grid = solve_grid(pursuers, np.array([-2.0, 1.0]), wedge_angle=RIGHT, v_e=0.7)
    assert list(grid.strategy[1:]) == ["obstacle", "star"]
    assert math.isnan(grid.time[1]) and np.isnan(grid.heading[1]).all()
    assert set(grid.strategy) <= set(STRATEGIES)


def _claims_hold(s, e0, v_e, theta):
    wedge = wedge_polygon(theta)
    horizon = s.time if math.isfinite(s.time) else s.end_time() + 1.0
    ts, path = s.trajectory(150)
    speeds = np.hypot(*np.diff(path, axis=0).T) / np.maximum(np.diff(ts), 1e-300)
    assert np.all(speeds <= 1.0 + 1e-6), "trajectory exceeds v_p"
    for t in np.linspace(0, horizon, 120)[:-1]:
        p = s.position(t)
        assert not shapely.contains_xy(wedge, *p), f"pursuer inside the obstacle at t={t}"
        assert disc_visible(p, e0, v_e * t, wedge), f"disc not visible at t={t:.4f} < T*={s.time:.4f}"


@pytest.mark.parametrize("seed", range(40))
def test_claimed_trajectory_keeps_the_disc_visible(seed):
    rng = np.random.default_rng(100 + seed)
    theta = rng.uniform(math.radians(30), math.radians(150))
    v_e = rng.uniform(0.3, 1.5)
    while True:
        p, e = random_point(rng, theta), random_point(rng, theta)
        s = solve(p, e, wedge_angle=theta, v_e=v_e)
        if s.strategy in ("to_star", "class1", "class2"):
            break
    _claims_hold(s, e, v_e, theta)


def test_class2_example_from_paper_like_setup():
    # Pursuer low in U, evader high in S*-side: the straight class-1 run loses the disc, so the
    # solver must switch (class 2). The trajectory claim is checked independently.
    rng = np.random.default_rng(7)
    found = 0
    for _ in range(4000):
        p, e = random_point(rng, RIGHT), random_point(rng, RIGHT)
        s = solve(p, e, wedge_angle=RIGHT, v_e=0.9)
        if s.strategy == "class2" and math.isfinite(s.time):
            assert 0 < s.switch_time < s.time
            _claims_hold(s, e, 0.9, RIGHT)
            found += 1
            if found == 3:
                break
    assert found == 3


def test_race_tie_is_a_pursuer_win():
    # The pursuer reaches O exactly when the evader's disc does (|p| = v_p R_e / v_e = 1, and the
    # disc never binds on the way): the run ends in S*. It used to raise "no feasible strategy".
    p, e = (0.8660254032608398, 0.5000000009068998), (-0.4713967369414409, 0.8819212642866493)
    s = solve(p, e, wedge_angle=math.pi / 3, v_e=1.0)
    assert s.time == math.inf and s.strategy == "to_star"
    assert solve_grid(np.array(p), np.array(e), wedge_angle=math.pi / 3, v_e=1.0).time[0] == math.inf


@pytest.mark.parametrize("wedge_deg", [30, 60, 90, 135])
def test_dense_grid_never_fails(wedge_deg):
    """Every cell of a dense grid (exact ratios, collinear and tie cases included) has an answer."""
    theta = math.radians(wedge_deg)
    xs = np.linspace(-4, 4, 161)
    pts = np.array([(x, y) for x in xs for y in xs])
    for evader in ([1.5, 1.5], [-1.0, 2.0], [0.5, 0.0], [-2.0, -0.5]):
        g = solve_grid(pts, np.array(evader), wedge_angle=theta, v_e=1.0)
        assert set(g.strategy) <= set(STRATEGIES)
        free = g.strategy != "obstacle"
        assert not np.isnan(g.time[free]).any()
