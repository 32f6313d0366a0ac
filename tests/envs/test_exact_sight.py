"""The tests' exact sight referee (`tests.envs.exact_sight`) against shapely and hand-made cases."""

from __future__ import annotations

import numpy as np
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Polygon

from tests.envs.exact_sight import exact_sees, sees
from vistrack.envs.maps import load_map

SHARP = [np.array([[19.0, 9.842904415646041], [19.0, 10.157095584353959], [10.0, 10.0]])]
"""A thin triangle with a 2-degree tip at (10, 10)."""


def test_a_sight_line_crossing_a_sharp_tip_by_1e_15_is_blocked():
    """Found by the batch differential test: GEOS calls this segment clear; it crosses both edges
    at the tip (strict sign changes of exact orientations), so it meets the interior."""
    a, b = np.array([12.472264990188739, 13.708397485283108]), np.array([7.5, 6.25])
    assert not LineString([a, b]).relate_pattern(Polygon(SHARP[0]), "T********")  # shapely: clear
    assert not exact_sees(a, b, SHARP) and not sees(a, b, SHARP)


def test_boundary_contacts_see_and_interiors_block():
    sq = [np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])]
    assert exact_sees((-1.0, -1.0), (2.0, 2.0), sq) is False  # the diagonal
    assert exact_sees((-1.0, 1.0), (1.0, -1.0), sq) is True  # through the vertex (0, 0) only
    assert exact_sees((-1.0, 0.0), (2.0, 0.0), sq) is True  # along an edge
    assert exact_sees((0.5, 0.5), (0.5, 0.5), sq) is False  # a point inside
    assert exact_sees((1.0, 0.5), (1.0, 0.5), sq) is True  # a point on the boundary


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_exact_referee_agrees_with_shapely_away_from_vertices(seed):
    tmap = load_map("office")
    rng = np.random.default_rng(seed)
    lo, hi = np.array(tmap.bounds[:2]), np.array(tmap.bounds[2:])
    a, b = rng.uniform(lo, hi, 2), rng.uniform(lo, hi, 2)
    verts = np.concatenate(tmap.obstacles)
    if (shapely.distance(shapely.points(verts), LineString([a, b])) < 1e-6).any():
        return  # near a vertex shapely is not the referee
    want = not any(LineString([a, b]).relate_pattern(Polygon(p), "T********") for p in tmap.obstacles)
    assert exact_sees(a, b, tmap.obstacles) == want
