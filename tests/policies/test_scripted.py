"""Every registered policy: valid actions everywhere; the scripted ones do what they claim."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.policies.policy_helpers import free_visible_pairs, state  # tests/policies helper module
from vistrack.envs.maps import load_map
from vistrack.envs.params import MIN_MAGNITUDE
from vistrack.policies.base import Policy
from vistrack.policies.evaders import WaypointEvader, random_path
from vistrack.policies.map_corners import MapCorners, edge_clearance, inside_obstacle, segments_clear
from vistrack.policies.play import play
from vistrack.policies.pursuers import MaxMinEscapePursuer, shadow_escape_times
from vistrack.policies.registry import entries, make

MAPS = ("corner", "pillars", "office", "random")
MAP_PARAMS = {"random": {"n_obstacles": 3}}  # fewer distinct corners: fewer game tables to build

FROZEN = MIN_MAGNITUDE  # the slowest speed a game takes (m/s): an agent that stays where it is


@pytest.mark.parametrize("map_name", MAPS)
@pytest.mark.parametrize("entry", [e for e in entries() if e.kind != "learned"], ids=lambda e: f"{e.role}-{e.name}")
def test_actions_valid(entry, map_name):
    tmap = load_map(map_name, **MAP_PARAMS.get(map_name, {}))
    agent = f"{entry.role}_0"
    policy = make(entry.name, agent)
    assert isinstance(policy, Policy) and policy.agent == agent
    policy.reset(seed=1)
    for p, e in free_visible_pairs(tmap, 6, seed=len(map_name)):
        a = policy.act(np.zeros(4, np.float32), state(tmap, p, e))
        assert a.shape == (2,) and a.dtype == np.float32
        assert np.all(np.isfinite(a)) and np.all(np.abs(a) <= 1.0)


@pytest.mark.parametrize("name", ["greedy", "field-distance", "field-time", "max-min-escape", "corner"])
def test_pursuer_keeps_frozen_evader(name):
    """A frozen evader in the open next to the corner: a sensible pursuer never loses it."""
    (r,) = play({"pursuer_0": name, "evader_0": make("random", "evader_0")}, [0],
                env_kwargs={"map": "corner", "dt": 0.2, "max_cycles": 40, "v_e": FROZEN},
                starts={0: {"pursuer_0": (6.0, 1.0), "evader_0": (0.5, 4.0)}})
    assert r.winner == "pursuer"


def test_keep_distance_converges():
    (r,) = play({"pursuer_0": make("keep-distance", "pursuer_0", distance=3.0), "evader_0": "random"}, [0],
                env_kwargs={"map": "pillars", "dt": 0.1, "max_cycles": 120, "v_e": FROZEN},
                starts={0: {"pursuer_0": (1.0, 2.0), "evader_0": (1.0, 12.0)}}, record=True)
    traj = r.trajectory
    gap = np.hypot(*(traj["pursuer_0"][-1] - traj["evader_0"][-1]))
    assert gap == pytest.approx(3.0, abs=1e-3)


def test_max_min_escape_prefers_seeing_around_the_corner():
    """Corner map, pursuer in U, evader in L near its shadow ray: a move beats standing still."""
    tmap = load_map("corner")
    pol = MaxMinEscapePursuer("pursuer_0")
    st = state(tmap, (3.0, 1.0), (-2.0, -0.2))
    a = pol.act(None, st)
    mc = MapCorners.of(tmap)
    cand = st.positions["pursuer_0"] + 0.1 * pol._dirs
    esc = shadow_escape_times(cand, st.positions["evader_0"], 0.8, mc)
    chosen = st.positions["pursuer_0"] + 0.1 * a
    assert shadow_escape_times(chosen[None], st.positions["evader_0"], 0.8, mc)[0] == pytest.approx(esc.max())
    assert esc.max() > esc[0]  # strictly better than standing still


def test_shadow_escape_time_is_distance_to_shadow_ray():
    tmap = load_map("corner")  # vertex at O, pursuer at (2, 2): the shadow ray leaves O along (-1, -1)
    t = shadow_escape_times(np.array([[2.0, 2.0]]), np.array([-1.0, 0.0]), 0.5, MapCorners.of(tmap))
    assert t[0] == pytest.approx(math.sqrt(0.5) / 0.5)


def test_waypoint_evader_visits_its_waypoints():
    wps = [(2.0, 2.0), (2.0, 10.0), (1.5, 18.0)]  # all in sight of the frozen pursuer
    ev = WaypointEvader("evader_0", waypoints=wps)
    (r,) = play({"pursuer_0": "greedy", "evader_0": ev}, [0],
                env_kwargs={"map": "pillars", "dt": 0.1, "max_cycles": 250, "v_p": FROZEN, "v_e": 1.0},
                starts={0: {"pursuer_0": (1.0, 1.0), "evader_0": (1.5, 1.5)}}, record=True)
    path = r.trajectory["evader_0"]
    for w in wps:
        assert np.min(np.hypot(*(path - w).T)) < 1e-6


def test_random_path_is_free_and_straight_legs_clear():
    tmap = load_map("office")
    mc = MapCorners.of(tmap)
    start = np.array([1.0, 1.0])
    path = random_path(tmap, start, 8, np.random.default_rng(3), clearance=0.2)
    assert not inside_obstacle(path, mc).any() and (edge_clearance(path, mc) >= 0.2).all()
    legs_a, legs_b = np.vstack([start, path[:-1]]), path
    assert segments_clear(legs_a, legs_b, mc).all()


def test_waypoint_evader_rejects_bad_waypoints():
    with pytest.raises(ValueError, match="waypoints"):
        WaypointEvader("evader_0", waypoints=[(0.0, float("nan"))])


@pytest.mark.parametrize("evader", ["to-corner", "tangent"])
def test_evaders_escape_a_frozen_pursuer(evader):
    """Pursuer stuck in U, far from S*: both corner-seeking evaders get round the corner."""
    (r,) = play({"pursuer_0": make("random", "pursuer_0"), "evader_0": evader}, [0],
                env_kwargs={"map": "corner", "dt": 0.1, "max_cycles": 200, "v_p": FROZEN},
                starts={0: {"pursuer_0": (6.0, 0.5), "evader_0": (2.0, 4.0)}})
    assert r.winner == "evader"
    assert r.tracking_time < 20.0


def test_to_corner_evader_picks_a_corner_the_pursuer_cannot_see_around():
    tmap = load_map("pillars")
    ev = make("to-corner", "evader_0")
    p, e = np.array([1.0, 10.0]), np.array([9.0, 11.0])
    a = ev.act(None, state(tmap, p, e))
    mc = MapCorners.of(tmap)
    # the evader moves towards some convex vertex it sees (to within the orbit's offset)
    d = mc.vertices - e
    cos = (d @ a) / (np.hypot(*d.T) * np.hypot(*a))
    assert cos.max() > 0.9
