"""The policies' map queries through the grid (`vistrack.policies.map_index`) equal the numpy brute
force (`vistrack.policies.map_corners`), exactly, on maps up to 500 obstacles: random points, points
on vertices and edges (grazing), far-away points; and memory stays linear on the big map."""

from __future__ import annotations

import functools
import tracemalloc

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.envs.test_spatial import MAP_NAMES, points, tmap
from vistrack.envs import spatial
from vistrack.policies.map_corners import (
    MapCorners,
    edge_clearance,
    inside_obstacle,
    segments_clear,
    vertices_visible,
    vertices_visible_numpy,
)
from vistrack.policies.pursuers import shadow_escape_times

SETTINGS = settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
SMALL = tuple(n for n in MAP_NAMES if n != "random-3-500")  # the big map's brute force: its own test


@functools.cache
def corners(name: str, mode: str) -> MapCorners:
    with spatial.index_mode(mode):
        return MapCorners._build(tmap(name))


def chunked(fn, *arrays: np.ndarray) -> np.ndarray:
    """The brute force a point at a time (its (N, M, K) arrays would not fit on the big map)."""
    return np.concatenate([fn(*(x[i:i + 1] for x in arrays)) for i in range(len(arrays[0]))])


@SETTINGS
@given(name=st.sampled_from(SMALL), seed=st.integers(0, 2**31))
def test_queries_equal_the_brute_force(name: str, seed: int) -> None:
    check_queries(name, np.random.default_rng(seed), 4)


def test_queries_equal_the_brute_force_on_the_big_map() -> None:
    check_queries("random-3-500", np.random.default_rng(5), 1)


def check_queries(name: str, rng: np.random.Generator, n: int) -> None:
    grid, brute = corners(name, "grid"), corners(name, "brute")
    assert grid.indexed and not brute.indexed
    pts = points(tmap(name), rng, n)
    np.testing.assert_array_equal(vertices_visible(pts, grid), chunked(lambda x: vertices_visible_numpy(x, brute), pts))
    np.testing.assert_array_equal(vertices_visible(pts, brute), chunked(lambda x: vertices_visible_numpy(x, brute), pts))
    np.testing.assert_array_equal(inside_obstacle(pts, grid), chunked(lambda x: inside_obstacle(x, brute), pts))
    np.testing.assert_array_equal(edge_clearance(pts, grid), chunked(lambda x: edge_clearance(x, brute), pts))
    a, b = pts, pts[rng.permutation(len(pts))]
    clear = chunked(lambda x, y: segments_clear(x, y, brute), a, b)
    np.testing.assert_array_equal(segments_clear(a, b, grid), clear)
    if len(brute.vertices):  # segments ending on vertices (grazing their own polygons)
        v = brute.vertices[rng.integers(len(brute.vertices), size=len(pts))]
        np.testing.assert_array_equal(segments_clear(a, v, grid), chunked(lambda x, y: segments_clear(x, y, brute), a, v))
        np.testing.assert_array_equal(segments_clear(v, a, grid), chunked(lambda x, y: segments_clear(x, y, brute), v, a))


@pytest.mark.parametrize("name", ["pillars", "office", "corner"])
def test_sight_of_vertices_on_the_built_in_maps_equals_the_numpy_form(name: str) -> None:
    """`vertices_visible` runs compiled from one point up (the privileged policies' and the
    batched policies' sight tests): the numpy form's answers, exactly, for a batch of points in one
    call (random, on vertices, on edges) and for points one at a time."""
    from vistrack.envs.maps import load_map

    tm = load_map(name)
    mc = MapCorners.of(tm)
    assert not mc.indexed
    pts = points(tm, np.random.default_rng(11), 600)
    want = vertices_visible_numpy(pts, mc)
    assert want.any() and not want.all()
    np.testing.assert_array_equal(vertices_visible(pts, mc), want)
    np.testing.assert_array_equal(np.concatenate([vertices_visible(p[None], mc) for p in pts[:50]]), want[:50])


@SETTINGS
@given(name=st.sampled_from(MAP_NAMES), seed=st.integers(0, 2**31), v_e=st.sampled_from([0.3, 0.8, 1.7]))
def test_shadow_escape_times_equal_the_brute_force(name: str, seed: int, v_e: float) -> None:
    rng = np.random.default_rng(seed)
    pts = points(tmap(name), rng, 1 if name == "random-3-500" else 3)
    e = pts[rng.integers(len(pts))]
    grid, brute = corners(name, "grid"), corners(name, "brute")
    want = chunked(lambda c: shadow_escape_times(c, e, v_e, brute), pts)
    np.testing.assert_array_equal(shadow_escape_times(pts, e, v_e, grid), want)


def test_big_map_is_indexed_and_memory_stays_linear() -> None:
    mc = MapCorners._build(tmap("random-3-500"))
    assert mc.indexed and len(mc.vertices) > 1000
    pts = np.random.default_rng(0).uniform(mc.edges.min(axis=(0, 1)), mc.edges.max(axis=(0, 1)), (17, 2))

    def queries() -> None:
        vertices_visible(pts, mc)
        edge_clearance(pts, mc)
        inside_obstacle(pts, mc)
        segments_clear(pts, pts[::-1], mc)

    queries()  # compile every specialisation (the reversed view too) outside the measurement
    tracemalloc.start()
    queries()
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    n, m = len(pts), len(mc.vertices)
    # (N, M) outputs and a few MB of slack for whatever else the process allocates meanwhile; one
    # (N, M, K) array over the K ~ M edges would be >= N * M * M bytes (68 MB here as bools)
    assert peak < 64 * n * m + 8_000_000 < n * m * m // 4
    assert mc.index.nbytes < 1_000_000


def test_read_only_or_broadcast_arguments_meet_the_kernels_already_compiled() -> None:
    """numba compiles (or loads, ~3 ms per process) one specialization per argument layout and
    read-only flag: every query hands its kernel float64, C-contiguous, writeable points, whatever the
    caller passed (a broadcast start once cost a big map's first `waypoints` step 3-4 ms)."""
    from vistrack.policies import map_index

    grid = corners("random-3-500", "grid")
    pts = points(tmap("random-3-500"), np.random.default_rng(3), 8)

    def every_query(p: np.ndarray, q: np.ndarray) -> None:
        vertices_visible(p, grid)
        inside_obstacle(p, grid)
        edge_clearance(p, grid)
        segments_clear(p, q, grid)
        grid.index.shadow_distances(p, q[0])

    every_query(pts, pts[::-1].copy())
    kernels = [k for k in vars(map_index).values() if hasattr(k, "signatures")]
    before = {k: len(k.signatures) for k in kernels}
    frozen = pts.copy()
    frozen.flags.writeable = False
    every_query(frozen, frozen[::-1])  # read-only, and a reversed (negative-stride) view
    every_query(np.broadcast_to(pts[0], pts.shape), np.asfortranarray(pts))  # broadcast, Fortran order
    every_query(pts.astype(np.float32), pts.tolist())  # another dtype, a list
    assert {k: len(k.signatures) for k in kernels} == before
