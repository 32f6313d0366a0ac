"""The fixed info schema, accessors before reset(), and the clipping of huge finite actions."""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vistrack.envs import tracking_v0
from vistrack.envs.infos import WINNER_EVADER, WINNER_NAMES, WINNER_NONE, WINNER_PURSUER
from vistrack.envs.maps import validate_map
from vistrack.envs.tracking import TrackingEnv
from vistrack.envs.visibility import line_of_sight

SCHEMA = {"visible": bool, "time": float, "winner": int, "broke_at": np.ndarray}


def assert_schema(infos, agents):
    """Exactly the documented keys, with the documented Python types and shapes, for `agents`."""
    assert list(infos) == list(agents)
    for agent, info in infos.items():
        assert info.keys() == SCHEMA.keys(), agent
        for key, kind in SCHEMA.items():
            assert type(info[key]) is kind, (agent, key, type(info[key]))
        assert info["broke_at"].shape == (2,) and info["broke_at"].dtype == np.float64
        assert info["winner"] in (WINNER_NONE, WINNER_PURSUER, WINNER_EVADER)


@pytest.mark.parametrize(("map_name", "n_pursuers"), [("corner", 1), ("pillars", 3), ("office", 2)],
                         ids=["corner-1", "pillars-3", "office-2"])
def test_every_info_has_the_schema_and_means_what_it_says(map_name, n_pursuers):
    """Random play over several episodes (both endings): schema, time, visibility, winner, broke_at."""
    env = TrackingEnv(map=map_name, n_pursuers=n_pursuers, max_cycles=120, v_e=2.0)
    rng = np.random.default_rng(1)
    endings = set()
    for seed in range(12):
        _, infos = env.reset(seed=seed)
        run = rng.uniform(-1, 1, 2)  # the evader runs one way, the pursuers wander: both endings occur
        assert_schema(infos, env.possible_agents)
        assert all(i["winner"] == WINNER_NONE and i["time"] == 0.0 and not i["broke_at"].any()
                   for i in infos.values())
        steps = 0
        while env.agents:
            acts = {a: rng.uniform(-1, 1, 2) * 0.3 for a in env.agents} | {"evader_0": run}
            _, _, terms, truncs, infos = env.step(acts)
            steps += 1
            assert_schema(infos, env.possible_agents)
            s = env.world_state()
            evader = s.positions["evader_0"]
            sees = {a: line_of_sight(s.positions[a], evader, env.map) for a in s.visible}
            for a, info in infos.items():
                assert info["time"] == pytest.approx(steps * env.config.dt, abs=1e-12)
                expected = sees[a] if a in sees else any(sees.values())
                assert info["visible"] is expected, a
            ended = all(terms.values()) or all(truncs.values())
            want = (WINNER_EVADER if all(terms.values()) else WINNER_PURSUER) if ended else WINNER_NONE
            assert {i["winner"] for i in infos.values()} == {want}
            for info in infos.values():
                if want == WINNER_EVADER:
                    np.testing.assert_array_equal(info["broke_at"], evader)
                else:
                    assert not info["broke_at"].any()
        endings.add(want)
    assert endings == {WINNER_EVADER, WINNER_PURSUER}, "both endings were exercised"
    assert WINNER_NAMES[WINNER_EVADER] == "evader" and WINNER_NAMES[WINNER_PURSUER] == "pursuer"


def test_info_dicts_are_fresh_objects():
    env = TrackingEnv(map="corner", render_mode="rgb_array")
    env.reset(seed=0, options={"pursuer": (-2.0, -3.0), "evader": (1.0, 3.0)})
    while env.agents:
        *_, infos = env.step({"pursuer_0": np.zeros(2), "evader_0": np.array([0.0, -1.0])})
    frame = env.render()  # draws the env's own record of where LOS broke
    kept = infos["evader_0"]["broke_at"].copy()
    infos["pursuer_0"]["broke_at"][:] = 9.0
    np.testing.assert_array_equal(infos["evader_0"]["broke_at"], kept)
    assert np.array_equal(env.render(), frame)
    env.close()


def test_aec_infos_have_the_schema():
    aec = tracking_v0.env(map="office", n_pursuers=2)
    aec.reset(seed=3)
    assert_schema(aec.infos, aec.possible_agents)
    for agent in aec.agent_iter(max_iter=30):
        *_, info = aec.last()
        assert info.keys() == SCHEMA.keys()
        done = aec.terminations[agent] or aec.truncations[agent]
        aec.step(None if done else np.zeros(2, dtype=np.float32))


@pytest.mark.parametrize("accessor", ["state", "world_state"])
def test_accessors_before_reset_raise(accessor):
    env = TrackingEnv(map="pillars")
    with pytest.raises(RuntimeError, match=rf"{accessor}\(\) before reset\(\): call reset\(\) first"):
        getattr(env, accessor)()
    env.reset(seed=0)
    getattr(env, accessor)()
    while env.agents:  # after the episode: still the final world, no error
        env.step({a: np.ones(2) for a in env.agents})
    getattr(env, accessor)()


def open_env(v: float) -> TrackingEnv:
    """An unbounded plane with one small triangle far away: nothing blocks a one-step move."""
    plane = validate_map("open", [[(0.0, 0.0), (1.0, 0.0), (1.0, 1.0)]], None)
    env = TrackingEnv(map=plane, v_p=v, v_e=v)
    env.reset(seed=0, options={"pursuer": (50.0, 50.0), "evader": (52.0, 50.0)})
    return env


def expected_velocity(ax: float, ay: float, v: float) -> tuple[float, float]:
    """Clip to the unit disc, decided in exact rational arithmetic, direction from atan2 (no overflow)."""
    if Fraction(ax) ** 2 + Fraction(ay) ** 2 <= 1:
        return ax * v, ay * v
    theta = math.atan2(ay, ax)
    return v * math.cos(theta), v * math.sin(theta)


finite = st.floats(allow_nan=False, allow_infinity=False)


@settings(max_examples=150, deadline=None)
@given(ax=finite, ay=finite)
def test_any_finite_action_is_clipped_to_the_disc(ax, ay):
    env = open_env(v=2.0)
    env.step({"pursuer_0": np.array([ax, ay]), "evader_0": np.zeros(2)})
    got = env.world_state().velocities["pursuer_0"]
    np.testing.assert_allclose(got, expected_velocity(ax, ay, 2.0), rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("action", [[1.5e308, 1.5e308], [-1.7e308, 1e-300], [np.finfo(np.float32).max] * 2,
                                    np.array([3e38, -3e38], dtype=np.float32), [10**300, -(10**300)]],
                         ids=["double-max", "mixed", "float32-max", "float32-array", "python-ints"])
def test_huge_finite_actions_move_at_full_speed(action):
    env = open_env(v=1.0)
    env.step({"pursuer_0": action, "evader_0": np.zeros(2)})
    vel = env.world_state().velocities["pursuer_0"]
    assert math.hypot(*vel) == pytest.approx(1.0, abs=1e-9)
    a = np.asarray(action, dtype=np.float64)
    np.testing.assert_allclose(vel, expected_velocity(float(a[0]), float(a[1]), 1.0), atol=1e-9)


@pytest.mark.parametrize(("action", "match"), [
    ([np.inf, 1.0], "pursuer_0 is not finite"), ([-np.inf, -np.inf], "is not finite"),
    ([np.nan, 0.0], "is not finite"), ([10**400, 0], "too large for a float64"),
], ids=["inf", "minus-inf", "nan", "int-beyond-float64"])
def test_non_finite_actions_still_raise(action, match):
    env = open_env(v=1.0)
    with pytest.raises(ValueError, match=match):
        env.step({"pursuer_0": action, "evader_0": np.zeros(2)})
    np.testing.assert_array_equal(env.world_state().positions["pursuer_0"], [50.0, 50.0])
