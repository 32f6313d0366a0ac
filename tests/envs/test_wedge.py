"""Corner-game maps are recognised from their geometry (`find_wedge`), never from their params.

The independent check: a recognised map's obstacle, sampled at random points of the bounds
(shapely's point-in-polygon), is exactly the set of points whose polar angle about the found
apex, measured from edge0, lies in [-angle, 0]; a map that is not one wedge (no obstacle, a
finite triangle, a notch, two obstacles, the apex on a wall, a concave piece) is refused.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import Polygon

from vistrack.envs.maps import load_map, validate_map
from vistrack.envs.maps.wedge import find_wedge


def wedge_polygon(apex, phi, theta, cut=100.0, extra=0):
    """A wedge with apex `apex`, edge0 at world angle `phi`, obstacle angle `theta`, cut far away;
    `extra` collinear vertices inserted along edge0."""
    e0 = np.array([math.cos(phi), math.sin(phi)])
    e1 = np.array([math.cos(phi - theta), math.sin(phi - theta)])
    a = np.asarray(apex, dtype=float)
    far0, far1 = a + cut * e0, a + cut * e1
    back = a + cut * (e0 + e1) / max(np.hypot(*(e0 + e1)), 1e-9) * 1.5  # beyond both far points
    along = [a + (k + 1) / (extra + 1) * (far0 - a) for k in range(extra)]
    return [a, far1, back, far0, *reversed(along)]


def assert_is_the_wedge(tmap, wedge, n=4000, seed=0):
    rng = np.random.default_rng(seed)
    x0, y0, x1, y1 = tmap.bounds
    pts = rng.uniform([x0, y0], [x1, y1], size=(n, 2))
    inside = shapely.contains_xy(Polygon(tmap.obstacles[0]), pts[:, 0], pts[:, 1])
    d = pts - np.array(wedge.vertex)
    e0, e1 = np.array(wedge.edge0), np.array(wedge.edge1)
    ang0 = np.arctan2(d @ np.array([-e0[1], e0[0]]), d @ e0)  # polar angle from edge0, in (-pi, pi]
    in_cone = (ang0 <= 1e-9) & (ang0 >= -wedge.angle - 1e-9)
    assert np.array_equal(inside, in_cone)
    assert math.isclose(math.atan2(e1[0] * e0[1] - e1[1] * e0[0], e1 @ e0), wedge.angle, abs_tol=1e-9)


@pytest.mark.parametrize("deg", [10, 45, 60, 90, 135, 170])
def test_builtin_corner_map_is_the_solver_frame(deg):
    tmap = load_map("corner", wedge_deg=deg)
    w = find_wedge(tmap)
    assert w is not None and w.in_solver_frame()
    assert w.angle == tmap.params["wedge_angle"]
    assert w.edge1 == (math.cos(w.angle), -math.sin(w.angle))
    assert_is_the_wedge(tmap, w)


@settings(max_examples=40, deadline=None)
@given(ax=st.floats(-6, 6), ay=st.floats(-6, 6), phi=st.floats(-math.pi, math.pi),
       theta=st.floats(0.2, math.pi - 0.2), extra=st.integers(0, 2), rotate=st.integers(0, 6),
       clockwise=st.booleans())
def test_any_placed_wedge_is_found_with_its_frame(ax, ay, phi, theta, extra, rotate, clockwise):
    poly = wedge_polygon((ax, ay), phi, theta, extra=extra)
    poly = poly[rotate % len(poly):] + poly[:rotate % len(poly)]
    if clockwise:
        poly = poly[::-1]
    tmap = validate_map("w", [np.array(poly).tolist()], (-10, -10, 10, 10))
    w = find_wedge(tmap)
    assert w is not None
    assert np.allclose(w.vertex, (ax, ay), atol=1e-9)
    assert math.isclose(w.angle, theta, abs_tol=1e-9)
    assert np.allclose(w.edge0, (math.cos(phi), math.sin(phi)), atol=1e-9)
    assert_is_the_wedge(tmap, w, n=1500)


def test_params_never_make_a_corner_map():
    bounds = (-10, -10, 10, 10)
    assert find_wedge(validate_map("empty", [], bounds, params={"wedge_angle": math.pi / 2})) is None
    assert find_wedge(load_map("pillars")) is None and find_wedge(load_map("office")) is None
    # the corner map's geometry with a wrong wedge_angle in its params: the geometry's angle
    corner = load_map("corner")
    w = find_wedge(validate_map("c", [p.tolist() for p in corner.obstacles], corner.bounds,
                                params={"wedge_angle": 1.0}))
    assert w is not None and math.isclose(w.angle, math.pi / 2, abs_tol=1e-12)


@pytest.mark.parametrize("obstacles, bounds", [
    ([[[0, 0], [5, -1], [1, -5]]], (-10, -10, 10, 10)),                                  # a finite triangle
    ([[[0, 0], [0, -20], [20, -20], [20, 0]], [[-5, 5], [-4, 5], [-4, 6]]], (-10, -10, 10, 10)),  # two obstacles
    ([[[0, 0], [0, -20], [20, -20], [20, -3], [3, -3], [20, 0]]], (-10, -10, 10, 10)),    # a notch: two apices
    ([[[0, -10], [0, -20], [20, -20], [20, -10]]], (-10, -10, 10, 10)),                   # flush with a wall
    ([[[-20, 0], [0, 0], [0, -20], [20, -20], [20, 20], [-20, 20]]], (-10, -10, 10, 10)),  # reflex apex
    ([[[0, 0], [0, -20], [20, -20], [20, 0]]], None),                                     # no bounds
], ids=["triangle", "two-obstacles", "notch", "flush-wall", "reflex", "no-bounds"])
def test_other_maps_are_not_corner_maps(obstacles, bounds):
    assert find_wedge(validate_map("x", obstacles, bounds)) is None


def test_a_bend_is_refused_and_rounding_accepted():
    base = wedge_polygon((1.0, 2.0), 0.3, 1.1)
    rounded = np.round(np.array(base), 6)  # a map file with 6 decimals is still the wedge
    assert find_wedge(validate_map("r", [rounded.tolist()], (-10, -10, 10, 10))) is not None
    a, far0 = np.array(base[0]), np.array(base[3])
    e0 = (far0 - a) / np.hypot(*(far0 - a))
    normal = np.array([-e0[1], e0[0]])
    for bend, found in ((1e-3, False), (1e-8, True)):  # a vertex 5 m along edge0, off the line by `bend`
        poly = [*base[:4], a + 5 * e0 + bend * normal]
        assert (find_wedge(validate_map("b", [np.array(poly).tolist()], (-10, -10, 10, 10))) is not None) == found
