"""Pursuit fields (paper §IV): V*, both weightings, the evader term, the fallback, the geometry."""

from __future__ import annotations

import numpy as np
import pytest

from vistrack.envs.maps import load_map, validate_map
from vistrack.envs.visibility import line_of_sight_many
from vistrack.policies.corner import solve_grid
from vistrack.policies.fields import FieldPursuer, field_headings, solve_local
from vistrack.policies.map_corners import MapCorners, edge_clearance, inside_obstacle, vertices_visible

V = {"v_p": 1.0, "v_e": 0.8}


def free_points(tmap, n, seed, clearance=0.15):
    rng = np.random.default_rng(seed)
    mc = MapCorners.of(tmap)
    box = tmap.bounds or (-10.0, -10.0, 10.0, 10.0)
    pts = rng.uniform(box[:2], box[2:], size=(4 * n, 2))
    ok = ~inside_obstacle(pts, mc) & (edge_clearance(pts, mc) >= clearance)
    return pts[ok][:n]


@pytest.mark.parametrize("name", ["pillars", "office", "random"])
def test_vertex_visibility_matches_exact_line_of_sight(name):
    tmap = load_map(name)
    mc = MapCorners.of(tmap)
    pts = free_points(tmap, 400, seed=1)
    vis = vertices_visible(pts, mc)
    ref = np.stack([line_of_sight_many(pts, v, tmap) for v in mc.vertices], axis=1)
    assert (vis == ref).all()


def test_only_convex_vertices_are_corners():
    office = load_map("office")  # concave walls: L, T and C shapes
    mc = MapCorners.of(office)
    n_all = sum(len(p) for p in office.obstacles)
    assert 0 < len(mc.vertices) < n_all
    for poly, v, a, b in zip(mc.polygon, mc.vertices, mc.prev, mc.next, strict=True):
        assert np.cross(np.append(v - a, 0), np.append(b - v, 0))[2] > 0, f"reflex vertex {v} of obstacle {poly}"
    assert all(0 < c.wedge_angle < np.pi for c in mc.corners)


def test_local_games_are_v_star_and_match_the_solver():
    tmap = load_map("pillars")
    mc = MapCorners.of(tmap)
    p, e = np.array([2.0, 10.0]), np.array([9.0, 11.0])
    loc = solve_local(mc, p[None], e, exact=True, **V)
    both = vertices_visible(p[None], mc)[0] & vertices_visible(e[None], mc)[0]
    assert set(loc.corner) <= set(np.nonzero(both)[0]) and len(loc.corner) > 0
    for k, t, h in zip(loc.corner, loc.time, loc.heading, strict=True):
        c = mc.corners[k]
        ref = solve_grid(c.to_local(p), c.to_local(e), wedge_angle=c.wedge_angle, **V)
        assert t == pytest.approx(ref.time[0], rel=1e-9)
        assert h == pytest.approx(c.vec_to_world(ref.heading[0]), abs=1e-9)


@pytest.mark.parametrize("exact", [True, False], ids=["exact", "table"])
def test_weightings_follow_their_definitions(exact):
    tmap = load_map("pillars")
    mc = MapCorners.of(tmap)
    pts = free_points(tmap, 40, seed=2)
    e = np.array([9.0, 11.0])
    for p in pts:
        loc = solve_local(mc, p[None], e, exact=exact, **V)
        u = (e - p) / np.hypot(*(e - p))
        hd, fb_d = field_headings(mc, p[None], e, weighting="distance", evader_weight=0.0, exact=exact, **V)
        ht, fb_t = field_headings(mc, p[None], e, weighting="time", evader_weight=0.0, exact=exact, **V)
        if len(loc.corner) == 0:
            assert fb_d[0] and fb_t[0] and hd[0] == pytest.approx(u) and ht[0] == pytest.approx(u)
            continue
        d = np.hypot(*(mc.vertices[loc.corner] - p).T) + np.hypot(*(mc.vertices[loc.corner] - e).T)
        best = loc.heading[np.argmin(d)]
        if np.hypot(*best) > 0:
            assert hd[0] == pytest.approx(best, abs=1e-9)
        w = np.where(np.isfinite(loc.time), 1.0 / loc.time, 0.0)
        total = (w[:, None] * loc.heading).sum(axis=0)
        if np.hypot(*total) > 1e-12:
            assert ht[0] == pytest.approx(total / np.hypot(*total), abs=1e-9)
        else:
            assert fb_t[0] and ht[0] == pytest.approx(u)


def test_evader_term_and_unit_norm():
    tmap = load_map("pillars")
    mc = MapCorners.of(tmap)
    pts = free_points(tmap, 60, seed=3)
    e = np.array([9.0, 11.0])
    f0, fb = field_headings(mc, pts, e, weighting="time", evader_weight=0.0, **V)
    f1, _ = field_headings(mc, pts, e, weighting="time", evader_weight=0.7, **V)
    u = (e - pts) / np.hypot(*(e - pts).T)[:, None]
    assert np.hypot(*f1.T) == pytest.approx(np.ones(len(pts)))
    mix = f0 + 0.7 * u
    ok = ~fb & (np.hypot(*mix.T) > 1e-9)
    assert f1[ok] == pytest.approx(mix[ok] / np.hypot(*mix[ok].T)[:, None])
    assert f1[fb] == pytest.approx(u[fb])


def test_fallback_when_no_corner_is_shared():
    box = validate_map("box", [[(4.0, 4.0), (6.0, 4.0), (6.0, 6.0), (4.0, 6.0)]], (0.0, 0.0, 10.0, 10.0))
    mc = MapCorners.of(box)
    p, e = np.array([1.0, 5.0]), np.array([9.0, 5.0])  # either side of the square: no shared corner
    h, fb = field_headings(mc, p[None], e, weighting="time", **V)
    shared = vertices_visible(p[None], mc)[0] & vertices_visible(e[None], mc)[0]
    assert not shared.any()
    assert fb[0] and h[0] == pytest.approx([1.0, 0.0])
    empty = validate_map("empty", [], (0.0, 0.0, 10.0, 10.0))
    h, fb = field_headings(MapCorners.of(empty), p[None], e, weighting="distance", **V)
    assert fb[0] and h[0] == pytest.approx([1.0, 0.0])


@pytest.mark.parametrize("kwargs, match", [({"weighting": "speed"}, "weighting"),
                                           ({"evader_weight": -1.0}, "evader_weight"),
                                           ({"evader_weight": float("nan")}, "evader_weight")],
                         ids=["weighting", "negative", "nan"])
def test_bad_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        FieldPursuer("pursuer_0", **kwargs)


def test_field_pursuer_runs_in_concave_rooms():
    from vistrack.policies.play import play

    for weighting in ("distance", "time"):
        pol = FieldPursuer("pursuer_0", weighting=weighting)
        results = list(play({"pursuer_0": pol, "evader_0": "to-corner"}, range(3),
                            env_kwargs={"map": "office", "dt": 0.2, "max_cycles": 40}))
        assert len(results) == 3


@pytest.mark.parametrize("name", ["office", "random"])
def test_point_geometry_matches_shapely(name):
    from shapely.geometry import Point, Polygon

    tmap = load_map(name)
    mc = MapCorners.of(tmap)
    rng = np.random.default_rng(5)
    pts = rng.uniform(tmap.bounds[:2], tmap.bounds[2:], size=(500, 2))
    polys = [Polygon(p) for p in tmap.obstacles]
    inside = np.array([any(pg.contains(Point(*q)) for pg in polys) for q in pts])
    dist = np.array([min(pg.exterior.distance(Point(*q)) for pg in polys) for q in pts])
    assert (inside_obstacle(pts, mc) == inside).all()
    assert edge_clearance(pts, mc) == pytest.approx(dist, abs=1e-9)


@pytest.mark.parametrize("name", ["office", "random"])
def test_segment_clearance_matches_shapely(name):
    from shapely.geometry import LineString, Polygon

    from vistrack.policies.map_corners import segment_clearance

    tmap = load_map(name)
    mc = MapCorners.of(tmap)
    rng = np.random.default_rng(6)
    a = rng.uniform(tmap.bounds[:2], tmap.bounds[2:], size=(300, 2))
    b = a + rng.normal(0.0, 2.0, size=(300, 2))
    polys = [Polygon(p) for p in tmap.obstacles]
    ref = np.array([min(pg.exterior.distance(LineString([p, q])) for pg in polys) for p, q in zip(a, b, strict=True)])
    got = segment_clearance(a, b, mc)
    assert got == pytest.approx(ref, abs=1e-9)
    assert (got == 0).any() and (got > 0).any()  # both crossing and clear segments were drawn
