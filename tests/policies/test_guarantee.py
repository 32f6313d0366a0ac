"""The analytic corner pursuer: receding horizon, S* kept, realisable plans, the bound at small dt."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vistrack.envs.maps import load_map
from vistrack.policies.corner import solve
from vistrack.policies.corner_arena import plan_realisable
from vistrack.policies.corner_pursuer import CornerPursuer, exact_corner
from vistrack.policies.fields import FieldPursuer
from vistrack.policies.play import play

THETA = math.pi / 2
KW = {"map": "corner", "wedge_angle": THETA, "v_p": 1.0, "v_e": 0.8, "radius": 0.1}


def start_of(strategy: str, seed: int = 0) -> tuple[tuple, tuple, object]:
    """A realisable start whose solution has `strategy` and a finite T* (random search)."""
    rng = np.random.default_rng(seed)
    tmap = load_map("corner", wedge_angle=THETA)
    corner = exact_corner(tmap)
    for _ in range(20000):
        p, e = rng.uniform(-8, 8, 2), rng.uniform(-8, 8, 2)
        if min(np.hypot(*p), np.hypot(*e)) < 1.0 or (p[1] < 0.2 and p[0] > -0.2) or (e[1] < 0.2 and e[0] > -0.2):
            continue  # inside (or hugging) the wedge, which fills x > 0, y < 0
        try:
            sol = solve(p, e, wedge_angle=THETA, v_p=1.0, v_e=0.8)
        except (ValueError, RuntimeError):
            continue
        if sol.strategy == strategy and 1.0 < sol.time < math.inf and plan_realisable(sol, corner, tmap, 0.1):
            return tuple(p), tuple(e), sol
    raise AssertionError(f"no {strategy} start found")


@pytest.mark.parametrize("strategy", ["class1", "to_star"])
def test_tangent_evader_escapes_no_earlier_than_t_star(strategy):
    p, e, sol = start_of(strategy)
    for dt in (0.2, 0.1, 0.05):
        (r,) = play({"pursuer_0": "corner", "evader_0": "tangent"}, [0], env_kwargs={**KW, "dt": dt,
                    "max_cycles": math.ceil(2 * sol.time / dt) + 5}, starts={0: {"pursuer_0": p, "evader_0": e}})
        if r.winner == "evader":
            assert r.tracking_time + dt >= sol.time  # LOS held at every step time before T*
        if strategy == "class1":  # the best response meets the bound: escape within two steps of T*
            assert r.winner == "evader" and r.tracking_time <= sol.time + 2 * dt


def test_holds_still_inside_star_and_never_leaves_it():
    (r,) = play({"pursuer_0": "corner", "evader_0": "random"}, [3], env_kwargs={**KW, "dt": 0.2, "max_cycles": 80},
                starts={3: {"pursuer_0": (3.0, 1.5), "evader_0": (-6.0, 6.0)}}, record=True)
    assert r.winner == "pursuer"
    psi = np.mod(np.arctan2(*r.trajectory["pursuer_0"][:, ::-1].T), 2 * math.pi)
    inside = (psi >= math.pi - THETA - 1e-9) & (psi <= math.pi + 1e-9)
    first = int(np.argmax(inside))
    assert inside[first:].all() and first > 0  # it got there and stayed
    assert np.ptp(r.trajectory["pursuer_0"][first + 1:], axis=0) == pytest.approx([0.0, 0.0], abs=1e-9)


def test_plans_through_walls_are_not_realisable():
    tmap = load_map("corner", wedge_angle=THETA)
    corner = exact_corner(tmap)
    inner = solve((3.0, 2.0), (-3.0, -1.0), wedge_angle=THETA, v_p=1.0, v_e=0.8)
    assert plan_realisable(inner, corner, tmap, 0.1)
    # from near the top wall the class-1 run is perpendicular to the terminal line: up, into the wall
    wall = solve((8.408551638316164, 9.452016386597696), (-5.573511934763572, -5.127143146205324),
                 wedge_angle=THETA, v_p=1.0, v_e=0.8)
    assert wall.strategy == "class1" and not plan_realisable(wall, corner, tmap, 0.1)
    # a race straight at the vertex O (a 60 deg wedge) ends inside the agent's radius of the obstacle
    thin = load_map("corner", wedge_angle=math.radians(60))
    to_o = solve((4.0, 0.5), (-0.3, 9.0), wedge_angle=math.radians(60), v_p=1.0, v_e=0.8)
    assert to_o.strategy == "to_star" and np.allclose(to_o.position(to_o.end_time()), 0.0)
    assert not plan_realisable(to_o, exact_corner(thin), thin, 0.1)


def test_elsewhere_it_is_the_distance_field_without_evader_term():
    from tests.policies.policy_helpers import free_visible_pairs, state

    tmap = load_map("pillars")
    a, b = CornerPursuer("pursuer_0"), FieldPursuer("pursuer_0", weighting="distance", evader_weight=0.0)
    for p, e in free_visible_pairs(tmap, 10, seed=4):
        st = state(tmap, p, e)
        assert a.act(None, st) == pytest.approx(b.act(None, st))


def test_replans_every_step_against_a_lazy_evader():
    """Receding horizon: a frozen evader never escapes, even from a finite-T* start."""
    p, e, sol = start_of("class1", seed=2)
    pol = CornerPursuer("pursuer_0")
    (r,) = play({"pursuer_0": pol, "evader_0": "random"}, [0],
                env_kwargs={**KW, "v_e": 0.8, "dt": 0.1, "max_cycles": math.ceil(3 * sol.time / 0.1)},
                starts={0: {"pursuer_0": p, "evader_0": e}})
    assert r.winner == "pursuer" and pol.solver_errors == 0


def test_plan_realisable_is_the_whole_trajectory():
    """plan_realisable agrees with shapely on a dense polyline of the plan (walls and clearance),
    over random solutions of every strategy; it used to look at 33 samples only."""
    from shapely.geometry import LineString, Polygon, box

    rng = np.random.default_rng(8)
    theta = math.radians(60)
    tmap = load_map("corner", wedge_angle=theta)
    corner = exact_corner(tmap)
    obstacle = Polygon(tmap.obstacles[0])
    arena = box(*tmap.bounds).buffer(-0.1)
    checked = {True: 0, False: 0}
    for _ in range(400):
        p, e = rng.uniform(-9.5, 9.5, 2), rng.uniform(-9.5, 9.5, 2)
        try:
            sol = solve(p, e, wedge_angle=theta, v_p=1.0, v_e=1.1)
        except ValueError:
            continue
        if sol.strategy in ("star", "hidden"):
            continue
        ts = np.linspace(0.0, sol.end_time(), 2001)
        path = LineString(corner.to_world(np.array([sol.position(float(t)) for t in ts])))
        dense = bool(arena.buffer(1e-9).contains(path) and obstacle.exterior.distance(path) >= 0.1 - 1e-6
                     and not obstacle.intersects(path.interpolate(0.0)))
        if abs(obstacle.exterior.distance(path) - 0.1) < 1e-4:
            continue  # a graze within the dense polyline's own error: either verdict is right
        assert plan_realisable(sol, corner, tmap, 0.1) == dense, (p.tolist(), e.tolist(), sol.strategy)
        checked[dense] += 1
    assert min(checked.values()) >= 20
