"""Game semantics (termination, truncation, rewards, infos, placement, observations) and bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vistrack.envs.config import ConfigError, EnvConfig
from vistrack.envs.infos import WINNER_EVADER, WINNER_NONE, WINNER_PURSUER
from vistrack.envs.tracking import TrackingEnv

STILL = np.zeros(2, dtype=np.float32)
DOWN = np.array([0.0, -1.0], dtype=np.float32)
CORNER_START = {"pursuer": (-2.0, -3.0), "evader": (1.0, 3.0)}


def run(env, actions, limit=1000):
    """Step with fixed per-agent actions until the episode ends; returns the list of step outputs."""
    out = []
    while env.agents and len(out) < limit:
        out.append(env.step({a: actions[a] for a in env.agents}))
    return out


def test_termination_when_los_breaks_at_the_corner():
    """Evader walks down x = 1 past the line from the pursuer through the corner (y = 1.5 x)."""
    env = TrackingEnv(map="corner", v_e=0.8, dt=0.05)
    obs, infos = env.reset(seed=0, options=CORNER_START)
    assert infos["pursuer_0"].keys() == {"visible", "time", "winner", "broke_at"}
    assert infos["pursuer_0"]["visible"] is True and infos["pursuer_0"]["time"] == 0.0
    assert infos["pursuer_0"]["winner"] == WINNER_NONE and tuple(infos["pursuer_0"]["broke_at"]) == (0, 0)
    out = run(env, {"pursuer_0": STILL, "evader_0": DOWN})
    k = math.ceil((3.0 - 1.5) / (0.8 * 0.05))  # first step with y < 1.5
    assert len(out) == k
    _, rew, term, trunc, info = out[-1]
    assert term == {"pursuer_0": True, "evader_0": True} and not any(trunc.values())
    assert info["pursuer_0"]["visible"] is False and info["evader_0"]["visible"] is False
    assert info["pursuer_0"]["winner"] == WINNER_EVADER and info["pursuer_0"]["time"] == pytest.approx(k * 0.05)
    np.testing.assert_allclose(info["evader_0"]["broke_at"], [1.0, 3.0 - k * 0.04], atol=1e-9)
    assert all(o[2]["pursuer_0"] is False for o in out[:-1])
    returns = {a: sum(o[1][a] for o in out) for a in env.possible_agents}
    assert returns["pursuer_0"] == pytest.approx((k - 1) * 0.05)
    assert returns["evader_0"] == -returns["pursuer_0"]
    assert rew == {"pursuer_0": 0.0, "evader_0": 0.0} and env.agents == []
    with pytest.raises(RuntimeError, match="reset"):
        env.step({"pursuer_0": STILL, "evader_0": STILL})


def test_truncation_is_the_pursuers_win():
    env = TrackingEnv(map="corner", max_cycles=10)
    env.reset(seed=0, options=CORNER_START)
    out = run(env, {"pursuer_0": STILL, "evader_0": STILL})
    assert len(out) == 10
    _, rew, term, trunc, info = out[-1]
    assert not any(term.values()) and all(trunc.values())
    assert info["evader_0"]["winner"] == WINNER_PURSUER and tuple(info["evader_0"]["broke_at"]) == (0, 0)
    assert sum(o[1]["pursuer_0"] for o in out) == pytest.approx(0.5)
    assert rew["pursuer_0"] == pytest.approx(0.05)


def shaping(state, terminated, truncated):
    d = float(np.linalg.norm(state.positions["pursuer_0"] - state.positions["evader_0"]))
    return {"pursuer_0": -d, "evader_0": d}


@pytest.mark.parametrize(("reward", "last"), [("sparse", (-1.0, 1.0)), (shaping, None)],
                         ids=["sparse", "callable"])
def test_reward_shaping(reward, last):
    env = TrackingEnv(map="corner", reward=reward)
    env.reset(seed=0, options=CORNER_START)
    out = run(env, {"pursuer_0": STILL, "evader_0": DOWN})
    if last is not None:
        assert all(o[1] == {"pursuer_0": 0.0, "evader_0": 0.0} for o in out[:-1])
        assert (out[-1][1]["pursuer_0"], out[-1][1]["evader_0"]) == last
    else:
        e = np.array([1.0, 3.0 - len(out) * 0.04])
        assert out[-1][1]["evader_0"] == pytest.approx(np.linalg.norm(e - [-2.0, -3.0]))


def test_escape_needs_every_pursuer_blind():
    env = TrackingEnv(map="corner", n_pursuers=2, max_cycles=80)
    env.reset(seed=0, options={**CORNER_START, "pursuer_1": (5.0, 5.0)})
    out = run(env, {"pursuer_0": STILL, "pursuer_1": STILL, "evader_0": DOWN})
    assert len(out) == 80 and all(out[-1][3].values())     # truncated: pursuer_1 always saw it
    info = out[-1][4]
    assert info["pursuer_0"]["visible"] is False and info["pursuer_1"]["visible"] is True
    assert info["evader_0"]["visible"] is True
    assert env.world_state().positions["evader_0"][1] == pytest.approx(0.1, abs=1e-5)  # on the edge y = 0


def test_reset_samples_valid_visible_starts(make_env):
    from vistrack.envs.visibility import line_of_sight

    env = make_env(map="office")
    starts = set()
    for seed in range(20):
        env.reset(seed=seed)
        s = env.world_state()
        p, e = s.positions["pursuer_0"], s.positions["evader_0"]
        assert line_of_sight(p, e, env.map) and env._world.is_free(*p) and env._world.is_free(*e)
        starts.add((round(float(p[0]), 6), round(float(e[1]), 6)))
    assert len(starts) == 20


def test_options_place_exactly_and_validate():
    env = TrackingEnv(map="pillars")
    env.reset(seed=3, options={"pursuer_0": (1.0, 1.0), "evader": [2.0, 1.5]})
    s = env.world_state()
    assert tuple(s.positions["pursuer_0"]) == (1.0, 1.0) and tuple(s.positions["evader_0"]) == (2.0, 1.5)
    env.reset(seed=3, options={"evader": (2.0, 1.5)})  # the other agent is sampled, seeing it
    assert s.visible["pursuer_0"]
    bad = [({"pursuer": (8.0, 8.0)}, "overlaps an obstacle"),          # pentagon centre
           ({"pursuer": (0.05, 10.0)}, "overlaps"),                     # closer than the radius to a wall
           ({"pursuer": (25.0, 10.0)}, "overlaps"),                     # outside the bounds
           ({"pursuer": (8.0, 1.0), "evader": (8.0, 15.0)}, "does not see the evader"),
           ({"pursuer": (1.0, float("nan"))}, "finite"),
           ({"evader": (1.0, 2.0, 3.0)}, "finite"),
           ({"evader": "here"}, "pair")]
    for options, match in bad:
        with pytest.raises(ValueError, match=match):
            env.reset(seed=0, options=options)


def test_observation_layout():
    env = TrackingEnv(map="pillars", n_rays=4, n_corners=2)
    obs, _ = env.reset(options={"pursuer": (1.0, 1.0), "evader": (2.0, 1.5)})
    p, e = obs["pursuer_0"], obs["evader_0"]
    np.testing.assert_allclose(p[0:2], [(1.0 - 10) / 10, (1.0 - 10) / 10], rtol=1e-6)
    np.testing.assert_allclose(p[2:5], [0.0, 0.0, 0.0])
    np.testing.assert_allclose(p[5:10], [1.0 / 20, 0.5 / 20, 0.0, 0.0, 1.0], rtol=1e-6)
    np.testing.assert_allclose(e[5:7], [-1.0 / 20, -0.5 / 20], rtol=1e-6)
    # rays at 0, 90, 180, 270 degrees from (1, 1): the walls x = 20 (19 m), y = 20 (19 m), 1 m, 1 m
    np.testing.assert_allclose(p[10:14], np.array([19.0, 19.0, 1.0, 1.0]) / 20, rtol=1e-6)
    # nearest convex corners of (1, 1): (3, 3) then (3.5, 5.5) (the triangle at the lower left)
    np.testing.assert_allclose(p[14:18], np.array([2.0, 2.0, 2.5, 4.5]) / 20, rtol=1e-6)
    obs, *_ = env.step({"pursuer_0": np.array([3.0, 4.0]), "evader_0": STILL})  # clipped to the disc
    np.testing.assert_allclose(obs["pursuer_0"][2:4], [0.6, 0.8], rtol=1e-6)
    np.testing.assert_allclose(obs["pursuer_0"][4], 1 / 600)
    np.testing.assert_allclose(env.world_state().velocities["pursuer_0"], [0.6, 0.8], rtol=1e-9)


def test_corner_map_observation_repeats_its_single_corner():
    env = TrackingEnv(map="corner", n_corners=3)
    obs, _ = env.reset(options=CORNER_START)
    c = obs["pursuer_0"][-6:].reshape(3, 2)
    np.testing.assert_allclose(c, [[2.0 / 20, 3.0 / 20]] * 3, rtol=1e-6)


def test_world_state_is_a_snapshot():
    env = TrackingEnv(map="corner", v_p=1.5)
    env.reset(options=CORNER_START)
    s = env.world_state()
    assert s.map is env.map and s.dt == 0.05 and s.time == 0.0 and s.radius == 0.1
    assert s.max_speeds == {"pursuer_0": 1.5, "evader_0": 0.8} and s.visible == {"pursuer_0": True}
    s.positions["pursuer_0"][:] = 99.0
    assert env.world_state().positions["pursuer_0"][0] == -2.0
    env.step({"pursuer_0": STILL, "evader_0": STILL})
    assert env.world_state().time == pytest.approx(0.05)


@pytest.mark.parametrize(("action", "match"), [
    (np.array([np.nan, 0.0]), "evader_0 is not finite"),
    (np.array([np.inf, 0.0], dtype=np.float32), "evader_0 is not finite"),
    (np.zeros(3), r"shape \(2,\)"),
    (np.zeros((1, 2)), r"shape \(2,\)"),
    (0.5, r"shape \(2,\)"),
    ("up", "2 numbers"),
    (None, r"shape \(2,\)|2 numbers"),
], ids=["nan", "inf", "three", "nested", "scalar", "string", "none"])
def test_bad_actions(action, match):
    env = TrackingEnv(map="corner")
    env.reset(seed=0)
    with pytest.raises(ValueError, match=match):
        env.step({"pursuer_0": STILL, "evader_0": action})
    before = env.world_state().positions["evader_0"]
    assert np.all(np.isfinite(before))


def test_bad_action_dicts():
    env = TrackingEnv(map="corner")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="no action for evader_0"):
        env.step({"pursuer_0": STILL})
    with pytest.raises(ValueError, match="unknown or finished agents"):
        env.step({"pursuer_0": STILL, "evader_0": STILL, "pursuer_7": STILL})
    with pytest.raises(ValueError, match="must be a dict"):
        env.step([STILL, STILL])


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"v_pp": 1.0}, "unknown env argument 'v_pp'.*did you mean 'v_p'"),
    ({"v_p": -1.0}, "v_p must be"), ({"v_e": float("nan")}, "v_e must be"),
    ({"dt": 0}, "dt must be"), ({"radius": True}, "radius must be"),
    ({"max_cycles": 0}, "max_cycles must be"), ({"max_cycles": 2.5}, "max_cycles must be"),
    ({"n_rays": -1}, "n_rays"), ({"n_pursuers": 0}, "n_pursuers"),
    ({"reward": "dense"}, "reward must be"), ({"wedge_angle": 4.0}, "wedge_angle"),
    ({"map": "nowhere"}, "unknown map 'nowhere'"), ({"map": 7}, "map must be"),
    ({"render_mode": "ansi"}, "render_mode"),
], ids=lambda v: str(v)[:20])
def test_bad_kwargs(kwargs, match):
    with pytest.raises(ValueError, match=match):
        TrackingEnv(**kwargs)


def test_typo_is_also_a_type_error_and_config_objects_work(tmp_path):
    with pytest.raises(TypeError):
        TrackingEnv(max_steps=10)
    assert issubclass(ConfigError, ValueError)
    env = TrackingEnv(EnvConfig(map="office", v_e=0.5), v_p=2.0)
    assert (env.config.v_e, env.config.v_p, env.map.name) == (0.5, 2.0, "office")
    bad = tmp_path / "bad.json"
    bad.write_text('{"name": "b", "obstacles": [[[0, 0], [1, 0]]]}')
    with pytest.raises(ValueError, match="bad.json.*obstacle 0"):
        TrackingEnv(map=str(bad))


def test_random_map_seed_and_wedge_kwargs():
    a = TrackingEnv(map="random", map_seed=3)
    b = TrackingEnv(map="random", map_seed=4)
    assert a.map.name == "random-3" and b.map.name == "random-4"
    c = TrackingEnv(map="corner", wedge_angle=1.0)
    assert c.map.params["wedge_angle"] == 1.0


@pytest.mark.parametrize("map_name", ["corner", "pillars", "office", "random"])
def test_observations_stay_in_their_box(map_name):
    """Full-speed random play, pressing into walls: every observation and state in its space."""
    env = TrackingEnv(map=map_name, n_pursuers=2, v_p=3.0, v_e=3.0, max_cycles=150)
    rng = np.random.default_rng(0)
    for seed in range(3):
        obs, _ = env.reset(seed=seed)
        while env.agents:
            assert all(env.observation_space(a).contains(o) for a, o in obs.items())
            assert env.state_space.contains(env.state())
            acts = {a: (rng.normal(size=2) * 3).astype(np.float32) for a in env.agents}
            obs, *_ = env.step(acts)
        assert all(env.observation_space(a).contains(o) for a, o in obs.items())


def test_open_map_observations_are_clipped():
    from vistrack.envs.maps import validate_map

    open_map = validate_map("open", [[(0.0, 0.0), (1.0, 0.0), (1.0, 1.0)]], None)
    env = TrackingEnv(map=open_map, v_p=50.0, v_e=50.0, max_cycles=40)
    obs, _ = env.reset(seed=0)
    while env.agents:
        obs, *_ = env.step({"pursuer_0": np.array([1.0, 0.0]), "evader_0": np.array([1.0, 0.01])})
    assert obs["pursuer_0"][0] == 1.0  # far beyond the view box: clipped
    assert env.observation_space("pursuer_0").contains(obs["pursuer_0"])


def test_huge_finite_actions_are_clipped_not_refused():
    env = TrackingEnv(map="pillars")
    env.reset(options={"pursuer": (1.0, 1.0), "evader": (2.0, 1.5)})
    huge = np.array([1.5e308, 1.5e308])
    env.step({"pursuer_0": huge, "evader_0": np.array([-1e300, 0.0])})
    v = env.world_state().velocities
    np.testing.assert_allclose(v["pursuer_0"], [math.sqrt(0.5), math.sqrt(0.5)], rtol=1e-12)
    np.testing.assert_allclose(v["evader_0"], [-0.8, 0.0], rtol=1e-12)
