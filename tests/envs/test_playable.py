"""Unplayable maps are refused when the env is built, with one line naming the map and the culprit.

The independent check is a brute force over a grid of candidate positions (cell centres), each
tested with the world's own exact clearance test (`World.is_free`) and the env's line of sight:
a map refused for "no free position" has no free grid position in that region (for "only x% is
free", at most a few), one refused for "no mutually visible start" has (almost) no visible pair
of free grid positions (at most 1%: a pair seeing each other across a grazing corner has
measure zero for the env's random draw), and a map accepted is played (the env draws starts
for several seeds).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from vistrack.envs.errors import InputError
from vistrack.envs.maps import load_map, save_map, validate_map
from vistrack.envs.maps.playable import check_playable
from vistrack.envs.tracking import TrackingEnv
from vistrack.envs.visibility import line_of_sight_many
from vistrack.envs.world import World


def square(x0, y0, x1, y1):
    return [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]


def grid_free(tmap, box, radius, n=40):
    """Free cell centres of an n x n grid over `box` (spawn box as given; the arena shrunk by the radius)."""
    world = World(tmap, radius, np.ones(2), 0.1)
    x0, y0, x1, y1 = box
    u = (np.arange(n) + 0.5) / n
    xs, ys = np.meshgrid(x0 + u * (x1 - x0), y0 + u * (y1 - y0))
    pts = np.stack([xs.ravel(), ys.ravel()], axis=1)
    return pts[[world.is_free(float(x), float(y)) for x, y in pts]]


def region(tmap, role, radius):
    box = (tmap.spawn or {}).get(role)
    if box is not None:
        return tuple(box)
    x0, y0, x1, y1 = World(tmap, radius, np.ones(2), 0.1).box
    return (x0 + radius, y0 + radius, x1 - radius, y1 - radius)


UNPLAYABLE = [
    ("cover", [square(-1, -1, 11, 11)], None, r"map 'cover': obstacle 0 covers the arena: no free position"),
    ("spawn-in-obstacle", [square(4, 4, 6, 6)], {"evader": [4.5, 4.5, 5.5, 5.5]},
     r"obstacle 0 covers spawn\['evader'\] \(4.5, 4.5, 5.5, 5.5\): no free position for an agent of radius 0.1 m"),
    ("two-cover", [square(-1, -1, 5.05, 11), square(4.95 + 0.2, -1, 11, 11)], None,
     r"obstacles 0, 1 together cover the arena"),
    ("spawn-hidden", [square(4.5, -1, 5.5, 11)], {"pursuer": [0.5, 0.5, 4, 9.5], "evader": [6, 0.5, 9.5, 9.5]},
     r"no mutually visible start: no free position in spawn\['pursuer'\] .* sees one in spawn\['evader'\] .*"
     r"obstacles 0 stand between them"),
    ("sliver", [square(-1, -1, 11, 10 - 0.2 - 1e-3)], None, r"only 0.0\d+% of the arena is free \(obstacles 0\)"),
]


@pytest.mark.parametrize("name, obstacles, spawn, message", UNPLAYABLE, ids=[u[0] for u in UNPLAYABLE])
def test_unplayable_maps_are_refused_naming_the_culprit(tmp_path, name, obstacles, spawn, message):
    tmap = validate_map(name, obstacles, (0, 0, 10, 10), spawn)
    with pytest.raises(InputError, match=message):
        TrackingEnv(map=tmap)
    save_map(tmap, tmp_path / f"{name}.json")
    with pytest.raises(InputError, match=rf"^map file '.*{name}.json': "):  # a file is named as the file
        TrackingEnv(map=str(tmp_path / f"{name}.json"))


def test_bounds_smaller_than_an_agent():
    tiny = validate_map("tiny", [], (0, 0, 0.15, 3))
    with pytest.raises(InputError, match=r"bounds \(0.0, 0.0, 0.15, 3.0\) leave no room for an agent of radius "
                                         r"0.1 m \(each side must be longer than 0.2 m\)"):
        TrackingEnv(map=tiny)
    TrackingEnv(map=tiny, radius=0.05).reset(seed=0)  # room for a smaller agent


def test_builtin_maps_are_playable_for_small_agents_only():
    for name in ("corner", "pillars", "office", "random"):
        check_playable(load_map(name), 0.1)
    with pytest.raises(InputError, match=r"map 'pillars': obstacles 0, 1, 2, 3, 4 together cover the arena"):
        check_playable(load_map("pillars"), 4.0)


@st.composite
def random_maps(draw):
    """Up to three random rectangles in a 10 m room, and maybe spawn boxes: many of them unplayable."""
    obstacles, shapes = [], []
    for _ in range(draw(st.integers(0, 3))):
        x0, y0 = draw(st.floats(-1, 9)), draw(st.floats(-1, 9))
        w, h = draw(st.floats(0.3, 11)), draw(st.floats(0.3, 11))
        cand = square(x0, y0, x0 + w, y0 + h)
        from shapely.geometry import Polygon

        poly = Polygon(cand)
        if any(poly.intersects(s) for s in shapes) or not poly.intersects(Polygon(square(0, 0, 10, 10))):
            continue
        obstacles.append(cand)
        shapes.append(poly)
    spawn = {}
    for role in ("pursuer", "evader"):
        if draw(st.booleans()):
            x0, y0 = draw(st.floats(0, 9)), draw(st.floats(0, 9))
            spawn[role] = [x0, y0, min(10.0, x0 + draw(st.floats(0.2, 5))), min(10.0, y0 + draw(st.floats(0.2, 5)))]
    return obstacles, spawn or None


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(random_maps())
def test_verdict_agrees_with_a_brute_force_grid(drawn):
    obstacles, spawn = drawn
    tmap = validate_map("r", obstacles, (0, 0, 10, 10), spawn)
    r = 0.1
    try:
        check_playable(tmap, r)
    except InputError as exc:
        msg = str(exc)
        if "no mutually visible start" in msg:
            p = grid_free(tmap, region(tmap, "pursuer", r), r, n=25)
            e = grid_free(tmap, region(tmap, "evader", r), r, n=25)
            a, b = np.repeat(p, len(e), axis=0), np.tile(e, (len(p), 1))
            assert line_of_sight_many(a, b, tmap.occluders).mean() <= 0.01, msg
        else:
            role = "evader" if "'evader'" in msg else "pursuer"
            box = region(tmap, role, r)
            free = grid_free(tmap, box, r, n=30)
            # no free grid position, or (for "only x% is free") at most the few of a sliver
            assert len(free) <= (0 if "only" not in msg else 0.01 * 30 * 30), msg
        return
    env = TrackingEnv(map=tmap, radius=r, n_rays=0)
    for seed in range(3):
        env.reset(seed=seed)  # the env's own rejection draw finds a start
