"""The random map at any obstacle count: valid (shapely), spawnable, the same maps as before where
they existed, and a clear error where the count does not fit."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from shapely.geometry import Polygon, box

from vistrack.envs.config import ConfigError
from vistrack.envs.maps import load_map, random_map, signed_area
from vistrack.envs.maps.builtins import random_room
from vistrack.envs.tracking import TrackingEnv


def all_pairs_random_polygons(seed: int, n_obstacles: int, side: float) -> list[np.ndarray]:
    """The generator as first written: every candidate compared with every placed obstacle."""
    rng = np.random.default_rng(seed)
    room = box(1.0, 1.0, side - 1.0, side - 1.0)
    polys, shapes = [], []
    for _ in range(200 * max(1, n_obstacles)):
        if len(polys) == n_obstacles:
            break
        n = int(rng.integers(3, 9))
        centre = rng.uniform(2.5, side - 2.5, size=2)
        ang = np.sort(rng.uniform(0.0, 2 * np.pi, size=n))
        if np.max(np.diff(np.r_[ang, ang[0] + 2 * np.pi])) > 0.9 * np.pi:
            continue
        rad = rng.uniform(0.8, 2.5) * rng.uniform(0.55, 1.0, size=n)
        poly = (centre + np.stack([rad * np.cos(ang), rad * np.sin(ang)], axis=1)).round(4)
        shape = Polygon(poly)
        if not shape.is_valid or not room.contains(shape):
            continue
        if any(shape.distance(o) < 0.8 for o in shapes):
            continue
        polys.append(poly)
        shapes.append(shape)
    return polys


def ccw(poly: np.ndarray) -> np.ndarray:
    return poly if signed_area(poly) > 0 else poly[::-1]


@pytest.mark.parametrize(("seed", "n"), [(0, 6), (1, 6), (5, 6), (2, 3), (1, 9), (3, 20), (4, 60)],
                         ids=lambda v: str(v))
def test_same_maps_as_the_all_pairs_generator(seed, n):
    """Bucketing the placed obstacles changes no draw: the maps of every earlier count are kept."""
    got = random_map(seed, n)
    ref = all_pairs_random_polygons(seed, n, random_room(n))
    assert len(got.obstacles) == len(ref) == n
    for a, b in zip(got.obstacles, ref, strict=True):
        np.testing.assert_array_equal(a, ccw(b))


@pytest.mark.parametrize("n", [5, 50, 500])
def test_big_maps_are_valid_and_spawnable(n):
    m = random_map(7, n)
    side = random_room(n)
    assert m.bounds == (0.0, 0.0, side, side) and len(m.obstacles) == n
    assert side == (20.0 if n <= 20 else pytest.approx(20.0 * math.sqrt(n / 20)))
    shapes = [Polygon(p) for p in m.obstacles]
    assert all(s.is_valid and s.exterior.is_simple for s in shapes)
    room = box(0.0, 0.0, side, side)
    assert all(room.contains(s) for s in shapes)
    tree = shapely.STRtree(shapes)
    i, j = tree.query(shapes, predicate="dwithin", distance=0.8 - 1e-9)
    assert np.all(i == j), "two obstacles closer than the 0.8 m gap"
    env = TrackingEnv(map="random", map_seed=7, n_obstacles=n)
    obs, _ = env.reset(seed=3)
    assert env.world_state().visible["pursuer_0"]
    assert all(env._world.clearance(p) >= env.config.radius for p in env._world.positions)
    assert obs["evader_0"].shape == env.observation_space("evader_0").shape


def test_counts_that_do_not_fit_raise_naming_them():
    with pytest.raises(ValueError, match=r"only \d+ of 40 obstacles fit a 20 m room"):
        random_map(0, 40, size=20.0)
    with pytest.raises(ValueError, match="size"):
        random_map(0, 5, size=3.0)
    with pytest.raises(ValueError, match="n_obstacles"):
        random_map(0, -1)


def test_obstacle_count_reaches_the_env_and_the_params():
    m = load_map("random", map_seed=2, n_obstacles=40, size=40.0)
    assert m.params == {"map_seed": 2, "n_obstacles": 40, "size": 40.0} and m.bounds[2] == 40.0
    env = TrackingEnv(map="random", map_seed=2, n_obstacles=40)
    assert len(env.map.obstacles) == 40 and env.map.params["n_obstacles"] == 40
    assert TrackingEnv(map="random", map_params={"n_obstacles": 40, "map_seed": 2}).map.params == env.map.params
    assert len(TrackingEnv(map="random").map.obstacles) == 6  # the default is unchanged
    with pytest.raises(ValueError, match="n_obstacles"):
        TrackingEnv(map="random", n_obstacles=-3)
    with pytest.raises(ConfigError, match="n_obstacles is a parameter of the 'random' map"):
        TrackingEnv(map="pillars", n_obstacles=40)
