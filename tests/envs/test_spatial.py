"""The spatial index returns exactly what the brute force returns (hypothesis, maps up to 500
obstacles): the same line-of-sight flags, the same range-scan distances bit for bit, the same
nearest-corner lists (ties in index order), the same broad-phase candidates.

References: `visibility.blocked_brute` (every segment against every edge, numpy), `RayCaster.brute`
(every origin, segment and ray, numpy), a stable argsort of every corner's squared distance, and
the batch's scan of every shape box (`batch.motion.near_shapes`) and pymunk's `bb_query`
(`World.near_shapes`). Line of sight is also checked against shapely on grazing segments.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Point, Polygon

from tests.envs.test_visibility import grid_map
from tests.envs.test_world import thin_walls_map
from vistrack.envs import spatial
from vistrack.envs import visibility as vis
from vistrack.envs.grid_kernels import boxes_meeting, nearest_grid_many
from vistrack.envs.maps import load_map, random_map, validate_map
from vistrack.envs.world import World

SETTINGS = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
MAP_NAMES = ("random-0-0", "random-1-6", "random-2-50", "random-3-500", "grid-0", "grid-1", "office",
             "corner-30", "thin", "open-40")


@functools.cache
def tmap(name: str):
    kind, *rest = name.split("-")
    if kind == "random":
        return random_map(int(rest[0]), int(rest[1]))
    if kind == "grid":
        return grid_map(int(rest[0]))
    if kind == "corner":
        return load_map("corner", wedge_angle=math.radians(int(rest[0])))
    if kind == "thin":
        return thin_walls_map()
    if kind == "open":  # no bounds: scans end at max_range, agents may be anywhere
        return validate_map("open", list(random_map(5, int(rest[0])).obstacles), None)
    return load_map(name)


@functools.cache
def occluders(name: str, index: bool) -> vis.Occluders:
    return vis.Occluders(tmap(name).obstacles, index=index)


def segments_of(m) -> tuple[np.ndarray, np.ndarray]:
    polys = list(m.obstacles)
    if m.bounds is not None:
        x0, y0, x1, y1 = m.bounds
        polys.append(np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]]))
    p = np.concatenate(polys) if polys else np.zeros((0, 2))
    q = np.concatenate([np.roll(x, -1, axis=0) for x in polys]) if polys else np.zeros((0, 2))
    return p, q


def view(m) -> tuple[np.ndarray, np.ndarray]:
    if m.bounds is not None:
        return np.array(m.bounds[:2]), np.array(m.bounds[2:])
    pts = np.concatenate(m.obstacles)
    return pts.min(axis=0) - 5.0, pts.max(axis=0) + 5.0


def points(m, rng: np.random.Generator, n: int) -> np.ndarray:
    """Uniform points in and around the view box, obstacle vertices, edge points (midpoints and
    quarter points, exact on grid maps), a few far away."""
    lo, hi = view(m)
    span = hi - lo
    out = [rng.uniform(lo - 0.1 * span, hi + 0.1 * span, (n, 2))]
    if m.obstacles:
        verts = np.concatenate(m.obstacles)
        nxt = np.concatenate([np.roll(x, -1, axis=0) for x in m.obstacles])
        k = rng.integers(len(verts), size=n)
        out += [verts[k], verts[k] + 0.5 * (nxt[k] - verts[k]), verts[k] + 0.25 * (nxt[k] - verts[k])]
    out.append(rng.uniform(-1e5, 1e5, (3, 2)))
    pts = np.concatenate(out)
    return pts[rng.permutation(len(pts))]


# ---------------------------------------------------------------- line of sight

@SETTINGS
@given(name=st.sampled_from(MAP_NAMES), seed=st.integers(0, 2**31))
def test_sight_flags_equal_the_brute_force(name, seed):
    m, rng = tmap(name), np.random.default_rng(seed)
    a = points(m, rng, 150)
    b = points(m, rng, 150)[:len(a)]
    if m.obstacles:  # through vertices (exactly on the line a, v, 2v - a) and along edges
        verts = np.concatenate(m.obstacles)
        v = verts[rng.integers(len(verts), size=60)]
        a = np.concatenate([a, a[:60], v, v])
        b = np.concatenate([b, 2 * v - a[:60], np.roll(v, 1, axis=0), v])  # the last: a == b
    grid, brute = occluders(name, True), occluders(name, False)
    assert grid.index and not brute.index
    np.testing.assert_array_equal(vis.blocked(a, b, grid), vis.blocked_brute(a, b, brute))


@pytest.mark.parametrize("name", ["grid-0", "grid-2", "random-3-500"])
def test_grazing_sight_matches_shapely(name):
    """Exactly grazing segments (vertices, edges, end points on the boundary) on the index path
    against shapely's exact predicate: the index must not lose any touching edge."""
    m = tmap(name) if name != "grid-2" else grid_map(2)
    occ = vis.Occluders(m.obstacles, index=True)
    rng = np.random.default_rng(5)
    verts = np.concatenate(m.obstacles)
    lo, hi = view(m)
    a, b = [], []
    for _ in range(700):
        v = verts[rng.integers(len(verts))]
        p = np.round(rng.uniform(lo, hi) * 8) / 8
        kind = rng.integers(3)
        if kind == 0:
            a.append(p), b.append(v + (v - p))
        elif kind == 1:
            a.append(p), b.append(v)
        else:
            poly = m.obstacles[rng.integers(len(m.obstacles))]
            k = rng.integers(len(poly))
            a.append(poly[k] - 0.5 * (poly[(k + 1) % len(poly)] - poly[k])), b.append(poly[(k + 1) % len(poly)])
    a, b = np.array(a), np.array(b)
    near = [i for i in range(len(a)) if LineString([a[i], b[i]]).length > 0]
    polys = [Polygon(p) for p in m.obstacles]
    ref = np.array([not any(LineString([a[i], b[i]]).relate_pattern(s, "T********") for s in polys)
                    for i in near])
    got = ~vis.blocked(a[near], b[near], occ)
    assert 0.05 < ref.mean() < 0.95
    np.testing.assert_array_equal(got, ref)
    # the scalar query (pymunk quick path, then the index) agrees too
    assert all(vis.line_of_sight(a[i], b[i], occ) == r for i, r in zip(near[:200], ref[:200], strict=True))


def test_points_inside_obstacles_see_nothing_through_the_index():
    m = tmap("random-3-500")
    occ = occluders("random-3-500", True)
    inside = np.array([Polygon(p).representative_point().coords[0] for p in m.obstacles[:100]])
    assert vis.blocked(inside, inside, occ).all()                     # degenerate segments
    assert vis.blocked(inside, inside + 1e-3, occ).all()             # short ones, wholly inside
    assert not any(Polygon(m.obstacles[0]).contains(Point(x)) for x in inside[1:2])


# ---------------------------------------------------------------- range scans

@SETTINGS
@given(name=st.sampled_from(MAP_NAMES), seed=st.integers(0, 2**31), n_rays=st.integers(1, 40),
       scale=st.sampled_from([1.0, 0.01, 1 / 31.62]), fixed=st.booleans())
def test_ray_distances_equal_the_brute_force_bit_for_bit(name, seed, n_rays, scale, fixed):
    m, rng = tmap(name), np.random.default_rng(seed)
    p, q = segments_of(m)
    if fixed:
        dirs = vis.ray_directions(n_rays)
    else:
        ang = rng.uniform(0, 2 * np.pi, n_rays)
        dirs = np.stack([np.cos(ang), np.sin(ang)], axis=1)
    max_range = float(rng.choice([1.0, 50.0, np.inf]))
    grid = vis.RayCaster(dirs, p * scale, q * scale, max_range * scale, index=True)
    brute = vis.RayCaster(dirs, p * scale, q * scale, max_range * scale, index=False)
    o = points(m, rng, 40) * scale
    got, ref = grid(o), brute(o)
    np.testing.assert_array_equal(got, ref)
    assert np.array_equal(np.signbit(got), np.signbit(ref)) or not np.any(ref == 0.0)


def test_scan_of_the_observation_equals_the_batch_brute_scan():
    """The scalar scan (index), its numpy brute force and the batch's compiled brute force: the
    same float64 operations per pair, so the same distances on the 500-obstacle map."""
    from vistrack.envs.batch.observe import scan

    m = tmap("random-3-500")
    p, q = segments_of(m)
    inv = 1.0 / 100.0
    caster = vis.RayCaster(vis.ray_directions(16), p * inv, q * inv, 1.0, index=True)
    o = points(m, np.random.default_rng(1), 300) * inv
    out = np.empty((len(o), 16))
    scan(np.ascontiguousarray(o), caster.table, 1.0, out)
    np.testing.assert_array_equal(caster(o), out)
    np.testing.assert_array_equal(caster.brute(o), out)


# ---------------------------------------------------------------- nearest corners

def lattice_corners(seed: int) -> np.ndarray:
    """Corners on a 1/4 m lattice: squared distances from lattice or half-lattice points are
    exact, so many corners tie."""
    rng = np.random.default_rng(seed)
    pts = np.unique(rng.integers(0, 160, size=(int(rng.integers(1, 800)), 2)), axis=0) / 4.0
    return pts[rng.permutation(len(pts))]


def stable_nearest(corners: np.ndarray, p: np.ndarray, need: int) -> np.ndarray:
    rel = corners[None, :, :] - p[:, None, :]
    d2 = rel[:, :, 0] * rel[:, :, 0] + rel[:, :, 1] * rel[:, :, 1]
    return np.argsort(d2, axis=1, kind="stable")[:, :need]


@SETTINGS
@given(seed=st.integers(0, 2**31), k=st.integers(1, 12), source=st.sampled_from(["lattice", *MAP_NAMES[1:4]]))
def test_nearest_corners_equal_a_stable_sort(seed, k, source):
    rng = np.random.default_rng(seed)
    if source == "lattice":
        corners = lattice_corners(seed)
        p = np.concatenate([rng.integers(-20, 180, (80, 2)) / 8.0, rng.uniform(-50, 90, (20, 2)),
                            rng.uniform(-1e6, 1e6, (2, 2))])
    else:
        corners = np.concatenate(tmap(source).obstacles)
        p = points(tmap(source), rng, 60)
    need = min(k, len(corners))
    grid = spatial.point_grid(corners, per_cell=float(rng.choice([0.5, 2.0, 8.0])))
    out = np.empty((len(p), need), dtype=np.int64)
    nearest_grid_many(np.ascontiguousarray(p), np.ascontiguousarray(corners), grid.arrays, need, out)
    np.testing.assert_array_equal(out, stable_nearest(corners, p, need))


def test_observer_corners_index_and_brute_agree_on_the_big_map():
    from vistrack.envs.tracking import TrackingEnv

    env = TrackingEnv(map="random", map_seed=3, n_obstacles=500)
    obs = env._observer
    assert obs.corner_index and obs._rays.index and env.map.occluders.index
    pn = points(env.map, np.random.default_rng(2), 400) / env._world.scale
    np.testing.assert_array_equal(obs.nearest_corners(pn), obs.nearest_corners_brute(pn))


# ---------------------------------------------------------------- broad phase

@SETTINGS
@given(name=st.sampled_from(["random-2-50", "random-3-500", "office", "thin", "corner-30"]),
       seed=st.integers(0, 2**31), reach=st.sampled_from([0.0, 0.1, 0.3, 3.0]))
def test_broad_phase_candidates_equal_every_box_scan_and_pymunk(name, seed, reach):
    from vistrack.envs.batch.motion import near_shapes

    m, rng = tmap(name), np.random.default_rng(seed)
    world = World(m, 0.1, np.array([1.0]), 0.05)
    bbs = np.ascontiguousarray(world.geometry.bbs)
    grid = spatial.box_grid(bbs[:, :2], bbs[:, 2:], per_cell=float(rng.choice([0.5, 1.0, 4.0])))
    stamp = np.zeros(len(bbs), dtype=np.int64)
    a = points(m, rng, 30)[:30]
    b = a + rng.normal(0, 0.5, a.shape)
    out, ref = np.empty(len(bbs), dtype=np.int64), np.empty(len(bbs), dtype=np.int64)
    for i, ((x0, y0), (x1, y1)) in enumerate(zip(a, b, strict=True)):
        g = reach + world.pad
        got = out[:boxes_meeting(min(x0, x1) - g, min(y0, y1) - g, max(x0, x1) + g, max(y0, y1) + g,
                                 bbs, grid.arrays, stamp, i + 1, out)]
        want = ref[:near_shapes(x0, y0, x1, y1, reach, world.pad, bbs, ref)]
        np.testing.assert_array_equal(got, want)
        assert got.tolist() == world.near_shapes(x0, y0, x1, y1, reach)


# ---------------------------------------------------------------- modes, memory

def test_index_mode_and_thresholds():
    small, big = tmap("random-1-6"), tmap("random-3-500")
    assert not vis.Occluders(small.obstacles).index and vis.Occluders(big.obstacles).index
    with spatial.index_mode("brute"):
        assert not vis.Occluders(big.obstacles).index
    with spatial.index_mode("grid"):
        assert vis.Occluders(small.obstacles).index
    with pytest.raises(ValueError, match="index mode"), spatial.index_mode("kd"):
        pass


def test_index_memory_stays_small_on_the_big_map():
    """Grids are a few hundred kB on 3,111 vertices; the scan's coefficient table, which the brute
    force keeps too, is the largest structure."""
    from vistrack.envs.tracking import TrackingEnv

    env = TrackingEnv(map="random", map_seed=0, n_obstacles=500)
    occ, obs = env.map.occluders, env._observer
    occ.grids()
    grids = sum(g.nbytes for g in occ.grids()) + obs._rays.grid.nbytes + obs.corner_grid.nbytes
    assert grids < 1_000_000
    assert obs._rays.table.nbytes == 8 * 6 * 16 * obs._rays.n_segments


# ---------------------------------------------------------------- conservative cells

def cells_near(p: np.ndarray, q: np.ndarray, meta: np.ndarray, dims: np.ndarray, rng) -> set[int]:
    """Cells (by floor) of points on segment p-q and of points up to 0.99 tol from it."""
    x0, y0, h, tol = meta
    t = np.concatenate([np.linspace(0, 1, 4001), rng.uniform(0, 1, 2000)])
    pts = p + t[:, None] * (q - p)
    ang = rng.uniform(0, 2 * np.pi, len(pts))
    pts = np.concatenate([pts, pts + 0.99 * tol * np.stack([np.cos(ang), np.sin(ang)], axis=1)])
    i = np.floor((pts[:, 0] - x0) / h).astype(int)
    j = np.floor((pts[:, 1] - y0) / h).astype(int)
    ok = (i >= 0) & (i < dims[0]) & (j >= 0) & (j < dims[1])
    return set((j[ok] * dims[0] + i[ok]).tolist())


@pytest.mark.parametrize("seed", range(4))
def test_segment_cells_cover_the_segment_within_tol(seed):
    """Registration (numpy) and traversal (the kernel) both visit every cell that a point of the
    segment, or a point within tol of it, lies in; segments end on cell boundaries and corners."""
    from vistrack.envs.grid_kernels import segment_cells as kernel_cells

    rng = np.random.default_rng(seed)
    g = spatial.segment_grid(rng.uniform(0, 10, (50, 2)), rng.uniform(0, 10, (50, 2)))
    x0, y0, h, tol = g.meta
    corners = np.stack([x0 + h * rng.integers(0, g.dims[0], 200), y0 + h * rng.integers(0, g.dims[1], 200)], 1)
    ends = np.concatenate([corners, rng.uniform(0, 10, (200, 2)), corners + rng.normal(0, tol, (200, 2))])
    buf = np.empty(3 * int(g.dims.sum()) + 8, dtype=np.int64)
    for _ in range(150):
        p, q = ends[rng.integers(len(ends))], ends[rng.integers(len(ends))]
        if rng.random() < 0.2:
            q = np.array([p[0], q[1]]) if rng.random() < 0.5 else np.array([q[0], p[1]])  # axis-aligned
        want = cells_near(p, q, g.meta, g.dims, rng)
        seg, cell = spatial.segment_cells(p[None], q[None], g.meta, g.dims)
        assert want <= set(cell.tolist())
        m = kernel_cells(p[0], p[1], q[0], q[1], g.meta, g.dims, buf)
        assert want <= set(buf[:m].tolist())
        assert m <= 3 * max(g.dims) + 3


def test_the_scalar_env_on_standard_maps_stays_numpy():
    """Below the thresholds the scalar env runs the plain numpy paths: numba is never imported."""
    import subprocess
    import sys

    code = ("import sys; from vistrack.envs.tracking import TrackingEnv\n"
            "for m in ('corner', 'pillars', 'office', 'random'):\n"
            "    e = TrackingEnv(map=m); e.reset(seed=0)\n"
            "    for _ in range(30):\n"
            "        e.step({a: e.action_space(a).sample() for a in e.agents}) if e.agents else e.reset()\n"
            "assert 'numba' not in sys.modules")
    subprocess.run([sys.executable, "-c", code], check=True)
