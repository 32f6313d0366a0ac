"""The contact narrow phase (`vistrack.envs.contact`) against Chipmunk's own C code, and the world
built on it against the former pymunk-only world.

Independent references: each pymunk shape's own `segment_query` / `point_query` (the C narrow
phase, without the spatial index whose radius handling differs between pymunk 7.3 and 7.4), and,
on pymunk >= 7.4, the former world (`tests/envs/pymunk_world.py`) that asked pymunk's space for
every contact. `scripts/check_pymunk.py` runs these tests and the motion tests under pymunk 7.3.1.
"""

from __future__ import annotations

import math

import numpy as np
import pymunk
import pytest

from tests.envs.pymunk_world import World as PymunkWorld
from vistrack.envs import contact
from vistrack.envs.contact import ContactGeometry
from vistrack.envs.maps import corner_map, load_map, random_map
from vistrack.envs.world import World

MAPS = {"pillars": load_map("pillars"), "office": load_map("office"), "sharp": corner_map(0.3),
        **{f"random-{k}": random_map(k) for k in range(3)}}
PYMUNK_74 = tuple(int(x) for x in pymunk.version.split(".")[:2]) >= (7, 4)


def pymunk_shapes(geo: ContactGeometry) -> list[pymunk.Shape]:
    """One free-standing pymunk shape per contact shape (no space, so no spatial index)."""
    space = pymunk.Space()
    body = space.static_body
    shapes: list[pymunk.Shape] = []
    for k in range(geo.n_polys):
        shapes.append(pymunk.Poly(body, [tuple(v) for v in geo.verts[geo.start[k]:geo.start[k + 1]]]))
    for w in geo.walls:
        shapes.append(pymunk.Segment(body, (w[0], w[1]), (w[2], w[3]), 0.0))
    space.add(*shapes)  # caches the world-frame vertices and normals
    return shapes


def queries(geo: ContactGeometry, rng: np.random.Generator, n: int) -> np.ndarray:
    """Sweeps (ax, ay, bx, by, r) that start near the shapes' vertices and faces and aim at them,
    graze them or run along them: most of them touch something."""
    verts = np.concatenate([geo.verts, geo.walls[:, :2]])
    out = np.empty((n, 5))
    for i in range(n):
        v = verts[rng.integers(len(verts))]
        a = v + rng.normal(0.0, 0.4, 2)
        kind = rng.integers(3)
        if kind == 0:
            b = v + rng.normal(0.0, 0.05, 2)          # at the vertex
        elif kind == 1:
            b = a + rng.normal(0.0, 0.5, 2)           # anywhere near
        else:
            b = a + (v - a) * rng.uniform(0.5, 3.0) + rng.normal(0.0, 1e-9, 2)   # through it
        out[i] = (*a, *b, rng.choice([0.0, 0.05, 0.1, 0.1000002, 0.4]))
    return out


@pytest.mark.parametrize("name", sorted(MAPS))
def test_sweeps_match_chipmunk_shape_by_shape(name):
    geo = ContactGeometry(MAPS[name])
    shapes = pymunk_shapes(geo)
    rng = np.random.default_rng(0)
    hits = 0
    for ax, ay, bx, by, r in queries(geo, rng, 600):
        for k, shape in enumerate(shapes):
            alpha, nx, ny = contact.shape_segment_query(*geo.arrays(), k, ax, ay, bx, by, r)
            ref = shape.segment_query((ax, ay), (bx, by), r)
            if ref is None or ref.shape is None:
                assert alpha == 1.0
                continue
            hits += alpha < 1.0
            assert (alpha, nx, ny) == (ref.alpha, ref.normal.x, ref.normal.y), (k, ax, ay, bx, by, r)
    assert hits > 300


@pytest.mark.parametrize("name", sorted(MAPS))
def test_point_queries_match_chipmunk(name):
    geo = ContactGeometry(MAPS[name])
    shapes = pymunk_shapes(geo)
    rng = np.random.default_rng(1)
    verts = np.concatenate([geo.verts, geo.walls[:, :2]])
    for _ in range(400):
        px, py = verts[rng.integers(len(verts))] + rng.normal(0.0, rng.choice([1e-6, 0.05, 1.0]), 2)
        for k, shape in enumerate(shapes):
            dist, _, _, gx, gy = contact.point_query(*geo.arrays(), k, px, py)
            ref = shape.point_query((px, py))
            assert (dist, gx, gy) == (ref.distance, ref.gradient.x, ref.gradient.y)


def test_face_normals_are_chipmunks():
    """Our planes reproduce pymunk's: a sweep straight at each face's midpoint hits that face."""
    geo = ContactGeometry(MAPS["pillars"])
    shapes = pymunk_shapes(geo)
    for k in range(geo.n_polys):
        vs = geo.verts[geo.start[k]:geo.start[k + 1]]
        for i in range(len(vs)):
            n = geo.normals[geo.start[k] + i]
            mid = (vs[i - 1] + vs[i]) / 2
            a, b = mid + 0.5 * n, mid - 0.1 * n
            ref = shapes[k].segment_query(tuple(a), tuple(b), 0.1)
            assert (ref.normal.x, ref.normal.y) == (n[0], n[1])
            assert math.isclose(ref.alpha, 0.4 / 0.6, rel_tol=1e-12)


def random_walk(world_cls, tmap, seed: int, steps: int = 200) -> np.ndarray:
    """Positions of 3 agents (1, 0.8, 6 m/s) on a random walk that half of the time drives at
    the nearest obstacle vertex (pressing into corners, grazing vertices)."""
    rng = np.random.default_rng(seed)
    speeds = np.array([1.0, 0.8, 6.0])
    world = world_cls(tmap, 0.1, speeds, 0.05)
    for i in range(3):
        world.positions[i] = world.sample_free(rng, None)
    verts = np.concatenate(tmap.obstacles)
    track = [world.positions.copy()]
    for _ in range(steps):
        cmd = rng.uniform(-1, 1, (3, 2))
        if rng.random() < 0.5:
            near = verts[np.argmin(((verts[None] - world.positions[:, None]) ** 2).sum(2), axis=1)]
            d = near - world.positions
            cmd = d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-9)
        cmd /= np.maximum(np.linalg.norm(cmd, axis=1, keepdims=True), 1.0)
        world.move(cmd * speeds[:, None])
        track.append(world.positions.copy())
    return np.stack(track)


@pytest.mark.skipif(not PYMUNK_74, reason="the pymunk-only reference world is right on pymunk >= 7.4 only")
@pytest.mark.parametrize("name", sorted(MAPS))
def test_world_moves_as_the_pymunk_world_did(name):
    """On pymunk 7.4 the world's moves are bit-identical to the former pymunk-only world's."""
    for seed in range(4):
        np.testing.assert_array_equal(random_walk(World, MAPS[name], seed),
                                      random_walk(PymunkWorld, MAPS[name], seed))


def test_sweep_near_a_face_it_approaches_at_a_grazing_angle():
    """The pymunk 7.3 failure: the sweep's centre line stays above the T's bar (its box) while
    the disc reaches it. The first contact is where the disc touches the top face y = 4.4."""
    world = World(load_map("office"), 0.1, np.array([1.0]), 0.05)
    a = math.radians(45.0)
    dx, dy = 0.05 * math.cos(a), -0.05 * math.sin(a)
    hit = world.first_hit(8.5, 4.52, dx, dy, 0.1)
    assert hit is not None
    alpha, nx, ny = hit
    assert (nx, ny) == (0.0, 1.0)
    assert 4.52 + alpha * dy == pytest.approx(4.5, abs=1e-12)
