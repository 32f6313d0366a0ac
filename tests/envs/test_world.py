"""Agents never overlap obstacles or leave the bounds (hypothesis over maps, speeds and actions),
and they slide along surfaces instead of sticking."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import Polygon

from vistrack.envs.errors import InputError
from vistrack.envs.maps import corner_map, load_map, random_map, validate_map
from vistrack.envs.world import World

RADIUS = 0.1


def thin_walls_map():
    """Walls 1 cm thick (a tenth of the radius), a 2-degree spike and a narrow slot."""
    spike = [(10.0, 10.0), (19.0, 10.0 + 9.0 * math.tan(math.radians(1.0))), (19.0, 10.0 - 9.0 * math.tan(
        math.radians(1.0)))]
    obstacles = [
        [(2.0, 5.0), (18.0, 5.0), (18.0, 5.01), (2.0, 5.01)],
        [(5.0, 12.0), (5.01, 12.0), (5.01, 19.0), (5.0, 19.0)],
        spike,
        [(1.0, 15.0), (4.75, 15.0), (4.75, 15.5), (1.0, 15.5)],   # slot 0.25 m wide next to the wall x = 5
    ]
    return validate_map("thin", obstacles, (0.0, 0.0, 20.0, 20.0))


MAPS = {"thin": thin_walls_map(), "sharp-corner": corner_map(0.15), "office": load_map("office"),
        **{f"random-{k}": random_map(k) for k in range(4)}}


def clearance(tmap, pts: np.ndarray) -> np.ndarray:
    """Distance of each point to the nearest obstacle (negative inside) and the bounds."""
    geoms = shapely.points(pts)
    d = np.full(len(pts), np.inf)
    for poly in tmap.obstacles:
        shape = Polygon(poly)
        dist = shapely.distance(geoms, shape)
        dist[shapely.contains(shape, geoms)] = -1.0
        d = np.minimum(d, dist)
    x0, y0, x1, y1 = tmap.bounds
    return np.minimum.reduce([d, pts[:, 0] - x0, x1 - pts[:, 0], pts[:, 1] - y0, y1 - pts[:, 1]])


@settings(max_examples=30, deadline=None)
@given(name=st.sampled_from(sorted(MAPS)), seed=st.integers(0, 2**31 - 1),
       speed=st.floats(0.2, 80.0), dt=st.sampled_from([0.02, 0.05, 0.2]),
       aim=st.floats(0.0, 1.0))
def test_agents_never_overlap_obstacles(name, seed, speed, dt, aim):
    """Random walks at up to 80 m/s (16 m per step at dt=0.2) against 1 cm walls, a 2-degree
    spike and a 0.15 rad wedge; with probability `aim` an agent drives straight at its nearest
    obstacle vertex (pressing into corners)."""
    tmap = MAPS[name]
    rng = np.random.default_rng(seed)
    world = World(tmap, RADIUS, np.array([speed, speed * 0.8, speed]), dt)
    for i in range(3):
        world.positions[i] = world.sample_free(rng, None)
    verts = np.concatenate(tmap.obstacles)
    track = [world.positions.copy()]
    for _ in range(60):
        cmd = rng.uniform(-1, 1, (3, 2))
        for i in range(3):
            if rng.random() < aim:
                near = verts[np.argmin(((verts - world.positions[i]) ** 2).sum(1))]
                cmd[i] = (near - world.positions[i]) / max(np.linalg.norm(near - world.positions[i]), 1e-9)
        cmd /= np.maximum(np.linalg.norm(cmd, axis=1, keepdims=True), 1.0)
        world.move(cmd * world.max_speeds[:, None])
        track.append(world.positions.copy())
    pts = np.concatenate(track)
    assert np.all(np.isfinite(pts))
    assert clearance(tmap, pts).min() >= RADIUS - 1e-9
    steps = np.linalg.norm(np.diff(np.stack(track), axis=0), axis=2)
    assert np.all(steps <= world.max_speeds * dt * (1 + 1e-9))  # never faster than commanded


def test_velocity_is_the_realised_displacement():
    world = World(load_map("pillars"), RADIUS, np.array([1.0, 1.0]), 0.05)
    world.positions[:] = [[1.0, 1.0], [10.0, 19.0]]
    world.move(np.array([[1.0, 0.0], [0.0, 1.0]]))   # the second one is pushed into the wall y = 20
    np.testing.assert_allclose(world.positions[0], [1.05, 1.0])
    np.testing.assert_allclose(world.velocities[0], [1.0, 0.0])
    assert world.positions[1, 1] <= 20.0 - RADIUS
    assert world.velocities[1, 1] == pytest.approx((world.positions[1, 1] - 19.0) / 0.05)


@pytest.mark.parametrize("angle", [10.0, 45.0, 80.0])
def test_slides_along_walls(angle):
    """Pushing into a wall at an angle keeps the tangential part of the motion."""
    world = World(load_map("office"), RADIUS, np.array([1.0]), 0.05)
    world.positions[0] = [8.5, 4.4 + RADIUS + 0.02]   # just above the T's crossbar (top at y = 4.4)
    a = math.radians(angle)
    direction = np.array([[math.cos(a), -math.sin(a)]])  # down and right, into the bar
    for _ in range(20):
        world.move(direction)
    x, y = world.positions[0]
    assert y == pytest.approx(4.4 + RADIUS, abs=1e-5)
    assert x - 8.5 == pytest.approx(20 * 0.05 * math.cos(a), abs=0.03)


def test_stops_in_a_concave_corner_without_tunnelling():
    """Inside the C-shaped room, driving into its inner corner at high speed ends in the corner."""
    world = World(load_map("office"), RADIUS, np.array([30.0]), 0.05)
    world.positions[0] = [15.0, 10.5]
    for _ in range(10):
        world.move(np.array([[30.0 / math.sqrt(2), 30.0 / math.sqrt(2)]]))
    np.testing.assert_allclose(world.positions[0], [17.6 - RADIUS, 12.6 - RADIUS], atol=1e-4)


def test_pickle_rebuilds_the_space():
    import pickle

    world = World(load_map("office"), RADIUS, np.array([1.0, 0.8]), 0.05)
    world.positions[:] = [[1.0, 1.0], [3.0, 3.0]]
    back = pickle.loads(pickle.dumps(world))
    for w in (world, back):
        for _ in range(30):
            w.move(np.array([[1.0, 0.3], [-0.2, 0.8]]))
    np.testing.assert_array_equal(world.positions, back.positions)


def test_sample_free_gives_up_loudly():
    full = validate_map("full", [[(0.05, 0.05), (0.95, 0.05), (0.95, 0.95), (0.05, 0.95)]], (0, 0, 1, 1))
    world = World(full, RADIUS, np.array([1.0]), 0.05)
    with pytest.raises(InputError, match="map 'full': no free position"):  # the map's fault: bad input
        world.sample_free(np.random.default_rng(0), None, tries=50)
