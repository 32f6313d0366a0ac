"""Line of sight is exact: against shapely on random and exactly-grazing segments, and against
its own integer fallback on near-grazing ones; range scans against shapely."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, Point, Polygon, box

from tests.envs.exact_sight import sees as reference_sees
from vistrack.envs import visibility as vis
from vistrack.envs.maps import load_map, random_map, validate_map


def grid_map(seed: int):
    """Random polygons on a 1/8 m grid: every coordinate and every construction below is exact."""
    rng = np.random.default_rng(seed)
    polys, shapes = [], []
    while len(polys) < 5:
        c = rng.integers(16, 144, size=2)
        n = int(rng.integers(3, 8))
        ang = np.sort(rng.uniform(0, 2 * np.pi, n))
        rad = rng.integers(4, 20, size=n)
        pts = np.unique(np.round(c + np.stack([rad * np.cos(ang), rad * np.sin(ang)], 1)).astype(int), axis=0)
        if len(pts) < 3:
            continue
        order = np.argsort(np.arctan2(pts[:, 1] - c[1], pts[:, 0] - c[0]))
        poly = pts[order] / 8.0
        shape = Polygon(poly)
        if not shape.is_valid or shape.area == 0 or any(shape.intersects(s) for s in shapes):
            continue
        polys.append(poly)
        shapes.append(shape)
    return validate_map("grid", polys, (0.0, 0.0, 20.0, 20.0))


MAPS = [load_map("pillars"), load_map("office"), random_map(3), load_map("corner", wedge_angle=1.0)]


@pytest.mark.parametrize("tmap", MAPS, ids=lambda m: m.name)
def test_random_segments_match_shapely(tmap):
    rng = np.random.default_rng(0)
    lo, hi = np.array(tmap.bounds[:2]), np.array(tmap.bounds[2:])
    a, b = rng.uniform(lo, hi, (1500, 2)), rng.uniform(lo, hi, (1500, 2))
    ref = np.array([reference_sees(x, y, tmap.obstacles) for x, y in zip(a, b, strict=True)])
    assert 0.1 < ref.mean() < 0.95  # both outcomes are well represented
    np.testing.assert_array_equal(vis.line_of_sight_many(a, b, tmap), ref)
    scalar = np.array([vis.line_of_sight(x, y, tmap) for x, y in zip(a, b, strict=True)])
    np.testing.assert_array_equal(scalar, ref)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_exactly_grazing_segments_match_shapely(seed):
    """Segments through vertices, along edges, ending on vertices and edges (all exact in floats)."""
    tmap = grid_map(seed)
    rng = np.random.default_rng(seed)
    verts = np.concatenate(tmap.obstacles)
    a, b = [], []
    for _ in range(1200):
        v = verts[rng.integers(len(verts))]
        p = rng.integers(0, 161, size=2) / 8.0
        kind = rng.integers(4)
        if kind == 0:
            a.append(p), b.append(v + (v - p) * rng.integers(1, 3))  # through the vertex
        elif kind == 1:
            a.append(p), b.append(v)  # ends on the vertex
        elif kind == 2:  # along the edge, beyond both ends or inside it
            poly = tmap.obstacles[rng.integers(len(tmap.obstacles))]
            k = rng.integers(len(poly))
            e0, e1 = poly[k], poly[(k + 1) % len(poly)]
            s, t = rng.integers(-2, 3, size=2) / 2.0
            a.append(e0 + s * (e1 - e0)), b.append(e1 + t * (e1 - e0))
        else:  # from an edge midpoint (on the boundary)
            poly = tmap.obstacles[rng.integers(len(tmap.obstacles))]
            k = rng.integers(len(poly))
            a.append((poly[k] + poly[(k + 1) % len(poly)]) / 2), b.append(p)
    a, b = np.array(a), np.array(b)
    ref = np.array([reference_sees(x, y, tmap.obstacles) for x, y in zip(a, b, strict=True)])
    assert 0.1 < ref.mean() < 0.95
    np.testing.assert_array_equal(vis.line_of_sight_many(a, b, tmap), ref)
    np.testing.assert_array_equal([vis.line_of_sight(x, y, tmap) for x, y in zip(a, b, strict=True)], ref)


@pytest.mark.parametrize("tmap", MAPS[:3], ids=lambda m: m.name)
def test_near_grazing_float_path_agrees_with_exact_integers(tmap):
    """Segments passing within float noise of a vertex (not exactly through it): the vectorised
    float path, the pymunk quick path and the exact integer decision must all agree."""
    rng = np.random.default_rng(1)
    verts = np.concatenate(tmap.obstacles)
    lo, hi = np.array(tmap.bounds[:2]), np.array(tmap.bounds[2:])
    occ = tmap.occluders
    for _ in range(400):
        v = verts[rng.integers(len(verts))]
        p = rng.uniform(lo, hi)
        q = v + (v - p) * rng.uniform(0.2, 2.0) + rng.normal(0, 1e-13, 2)
        exact = not vis._exact_blocked(p, q, occ)
        assert vis.line_of_sight(p, q, tmap) == exact
        assert bool(vis.line_of_sight_many(p, q, tmap)[0]) == exact


def test_basic_cases():
    square = [np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])]
    assert not vis.line_of_sight((-1, 0.5), (2, 0.5), square)       # through the middle
    assert vis.line_of_sight((-1, 1.0), (2, 1.0), square)           # along the top edge
    assert not vis.line_of_sight((-1, 2.0), (2, -1.0), square)      # anti-diagonal: (0,1) to (1,0)
    assert vis.line_of_sight((-1, 3.0), (3, -1.0), square)          # touches the vertex (1, 1) only
    assert vis.line_of_sight((-1, 1.0), (1, -1.0), square)          # touches the vertex (0, 0)
    assert not vis.line_of_sight((-1, -1), (2, 2), square)          # diagonal through two vertices
    assert not vis.line_of_sight((0.5, 0.5), (0.5, 0.5), square)    # a point inside sees nothing
    assert vis.line_of_sight((3, 3), (3, 3), square)
    assert not vis.line_of_sight((0.5, 0.5), (3, 3), square)        # from inside
    assert vis.line_of_sight((0, 0), (5, 5), [])                    # no obstacles
    np.testing.assert_array_equal(vis.visible_points((-1, 0.5), [[2, 0.5], [-1, 3], [0.5, -1]], square),
                                  [False, True, True])


def test_corner_terminal_line_is_still_visible():
    """On the corner map the LOS through the vertex (the paper's terminal line) still sees."""
    tmap = load_map("corner", wedge_angle=np.pi / 2)
    assert vis.line_of_sight((-3.0, -3.0), (3.0, 3.0), tmap)
    assert not vis.line_of_sight((-3.0, -3.0), (3.0, 2.999), tmap)
    assert vis.line_of_sight((-3.0, -3.0), (2.999, 3.0), tmap)


def test_occluders_pickle_and_bad_input():
    import pickle

    occ = load_map("office").occluders
    occ.space()
    back = pickle.loads(pickle.dumps(occ))
    assert back._space is None and vis.line_of_sight((1, 1), (19, 13), back) == vis.line_of_sight(
        (1, 1), (19, 13), occ)
    with pytest.raises(ValueError, match="obstacle 0"):
        vis.Occluders([np.array([[0.0, 0.0], [1.0, np.nan], [1.0, 1.0]])])


@pytest.mark.parametrize("tmap", [load_map("office"), random_map(5)], ids=lambda m: m.name)
def test_rays_match_shapely(tmap):
    x0, y0, x1, y1 = tmap.bounds
    walls = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
    polys = [*tmap.obstacles, walls]
    p = np.concatenate(polys)
    q = np.concatenate([np.roll(x, -1, axis=0) for x in polys])
    dirs = vis.ray_directions(24)
    caster = vis.RayCaster(dirs, p, q, 25.0)
    rng = np.random.default_rng(2)
    free = [pt for pt in rng.uniform((x0, y0), (x1, y1), (60, 2))
            if not any(Polygon(o).contains(Point(pt)) for o in tmap.obstacles)]
    origins = np.array(free[:20])
    got = caster(origins)
    rings = [Polygon(o).exterior for o in tmap.obstacles] + [box(x0, y0, x1, y1).exterior]
    boundary = shapely.union_all(rings)
    for i, o in enumerate(origins):
        for r, d in enumerate(dirs):
            hit = LineString([o, o + 40 * d]).intersection(boundary)
            ref = min(25.0, Point(o).distance(hit))
            assert got[i, r] == pytest.approx(ref, abs=1e-9)
