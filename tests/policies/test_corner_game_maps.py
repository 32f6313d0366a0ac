"""T* on a corner-game map follows its geometry: the same game moved and turned gives the same T*.

The reference is the built-in map in the solver's frame; the moved map's starts are mapped into
it with a rotation written here (not `Corner.to_local`).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.envs.map_fixtures import moved_corner  # tests/envs helper module
from vistrack.policies.corner import solve
from vistrack.policies.starts import corner_game, corner_t_star, finite_starts, sample_starts


@pytest.mark.parametrize("deg, turn, shift", [(90, 0.0, (0.0, 0.0)), (60, 0.9, (3.0, -2.0)),
                                              (135, -2.5, (-1.5, 4.0))], ids=["builtin-frame", "60deg", "135deg"])
def test_t_star_is_invariant_under_moving_the_map(deg, turn, shift):
    tmap, rot, t = moved_corner(deg, turn, shift)
    corner = corner_game(tmap)
    assert corner is not None and math.isclose(corner.wedge_angle, math.radians(deg), abs_tol=1e-9)
    starts = sample_starts({"map": tmap}, range(12))
    for start in starts.values():
        local = {a: (np.asarray(p) - t) @ rot for a, p in start.items()}  # back into the solver frame
        ref = solve(local["pursuer_0"], local["evader_0"], wedge_angle=math.radians(deg), v_e=0.8).time
        got = corner_t_star(start, corner, 1.0, 0.8)
        assert got == pytest.approx(ref, rel=1e-9) or (math.isinf(got) and math.isinf(ref))


def test_finite_starts_on_a_moved_map():
    tmap, rot, t = moved_corner(60, 0.9, (3.0, -2.0))
    starts, times = finite_starts({"map": tmap}, [0, 1, 2], corner_game(tmap), 1.0, 0.8)
    for seed, start in starts.items():
        local = {a: (np.asarray(p) - t) @ rot for a, p in start.items()}
        ref = solve(local["pursuer_0"], local["evader_0"], wedge_angle=math.radians(60), v_e=0.8).time
        assert math.isfinite(ref) and times[seed] == pytest.approx(ref, rel=1e-9)


QUARTER = np.array([[0.0, -1.0], [1.0, 0.0]])  # a quarter turn: exact in floats, and the square bounds map onto a square
SHIFT = np.array([3.0, -2.0])


def quarter_turned(deg: float):
    """The built-in corner map (bounds and all) turned a quarter about the origin, then shifted."""
    from vistrack.envs.maps import load_map, validate_map

    base = load_map("corner", wedge_deg=deg)
    x0, y0, x1, y1 = base.bounds  # a square about the origin: turned, the same square
    bounds = (x0 + SHIFT[0], y0 + SHIFT[1], x1 + SHIFT[0], y1 + SHIFT[1])
    moved = validate_map("turned", [(base.obstacles[0] @ QUARTER.T + SHIFT).tolist()], bounds,
                         params=dict(base.params))
    return base, moved


def episode(tmap, start, pursuer="corner", evader="tangent"):
    from vistrack.policies.play import play

    (res,) = play({"pursuer_0": pursuer, "evader_0": evader}, [0], record=True, starts={0: start},
                  env_kwargs={"map": tmap, "v_e": 0.8, "dt": 0.1, "max_cycles": 120})
    return res


@pytest.mark.parametrize("deg", [90, 60])
def test_corner_pursuer_and_tangent_evader_play_a_turned_corner_map_as_the_builtin(deg):
    """The exact game follows the geometry: on the map turned and moved (a rigid motion written
    here), both analytic players play the built-in map's episode, turned and moved."""
    base, moved = quarter_turned(deg)
    starts = sample_starts({"map": base}, range(4))
    for start in starts.values():
        ref = episode(base, start)
        got = episode(moved, {a: tuple(np.asarray(p) @ QUARTER.T + SHIFT) for a, p in start.items()})
        assert (got.steps, got.winner) == (ref.steps, ref.winner)
        for a, path in ref.trajectory.items():
            back = (np.asarray(got.trajectory[a]) - SHIFT) @ QUARTER  # into the built-in map's frame
            assert np.allclose(back, path, atol=1e-6), a


def test_params_wedge_angle_does_not_make_the_corner_pursuer_play_the_corner_game():
    """A map with no obstacle that claims a wedge_angle is played as the same map without it."""
    from vistrack.envs.maps import validate_map
    from vistrack.policies.corner_pursuer import exact_corner

    plain = validate_map("open", [], (-10, -10, 10, 10))
    claims = validate_map("open", [], (-10, -10, 10, 10), params={"wedge_angle": math.pi / 2})
    assert exact_corner(claims) is None
    start = {"pursuer_0": (-3.0, 1.0), "evader_0": (2.0, 2.5)}
    ref, got = episode(plain, start, evader="random"), episode(claims, start, evader="random")
    assert got.steps == ref.steps and all(np.array_equal(got.trajectory[a], ref.trajectory[a]) for a in ref.trajectory)


def test_finite_starts_keep_the_guarantee_in_the_arena():
    """Every finite-T* start the tournament draws is one the env's corner pursuer can carry out:
    played in the env (walls and disc agents), it tracks `tangent` for at least T* - 2 dt.

    Seed 19's first draw put the pursuer near the top wall with a class-1 run heading up (out of
    the arena): it lost sight at 0.72 T*; such starts are now redrawn (as the stress test does)."""
    from vistrack.policies.play import play

    kw = {"map": "corner", "map_params": {"wedge_deg": 90}}
    seeds = list(range(15, 25))
    from vistrack.envs.tracking import TrackingEnv

    env = TrackingEnv(**kw)
    starts, times = finite_starts(kw, seeds, corner_game(env.map), 1.0, 0.8)
    dt = env.config.dt
    env.close()
    for r in play({"pursuer_0": "corner", "evader_0": "tangent"}, seeds, env_kwargs=kw, starts=starts):
        assert r.tracking_time >= min(times[r.seed], 30.0) - 2 * dt, (r.seed, r.tracking_time, times[r.seed])
