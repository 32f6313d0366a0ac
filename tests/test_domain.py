"""The arithmetic's domain (`vistrack.envs.params.MAX_MAGNITUDE`): finite inputs so large (or so
small) that float64 arithmetic on them overflows are rejected where they enter, naming the
culprit, at every door: map files, env options and arguments, game parameters, the corner
solver, random maps, command-line flags. And the domain is not too tight: a map scaled to its
edge plays the very episodes of the 1 m scale map.

(The CLI fuzz test found the first case: ``vistrack partition --extent 1e308`` turned the grid
into inf and the solver's ValueError into a traceback.)
"""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vistrack.baselines.cli import main as cli_main
from vistrack.envs.batch import BatchTrackingEnv
from vistrack.envs.config import EnvConfig
from vistrack.envs.errors import InputError
from vistrack.envs.maps import load_map
from vistrack.envs.maps.validation import point_problem, validate_map
from vistrack.envs.params import MAX_MAGNITUDE, MIN_MAGNITUDE, GameParams, magnitude_problem, out_of_domain
from vistrack.envs.tracking import TrackingEnv
from vistrack.policies.corner import solve, solve_grid
from vistrack.policies.play import play

SQUARE = [[1, 1], [2, 1], [2, 2], [1, 2]]
beyond = st.floats(min_value=MAX_MAGNITUDE * 1.0001, max_value=1e308) | st.floats(min_value=-1e308,
                                                                                   max_value=-MAX_MAGNITUDE * 1.0001)


def test_the_domain_helpers():
    assert not out_of_domain([MAX_MAGNITUDE, -MAX_MAGNITUDE, 0.0])
    assert out_of_domain([0.0, MAX_MAGNITUDE * 1.01]) and out_of_domain(math.nan) and out_of_domain([math.inf])
    assert magnitude_problem(1.0) is None and magnitude_problem(MIN_MAGNITUDE) is None
    for bad in (1e308, 1e-308, 0.0, -1.0, math.nan, math.inf, True, "1"):
        assert magnitude_problem(bad) is not None


@settings(max_examples=30, deadline=None)
@given(big=beyond, where=st.sampled_from(["obstacle", "bounds", "spawn"]))
def test_a_map_file_beyond_the_domain_is_one_error_naming_the_part(tmp_path_factory, big, where):
    data = {"name": "x", "bounds": [0, 0, 10, 10], "obstacles": [SQUARE]}
    if where == "obstacle":
        data["obstacles"] = [SQUARE, [[3, 3], [big, 3], [3, 4]]]
    elif where == "bounds":
        data["bounds"] = [0, 0, abs(big), abs(big)]
    else:
        data["spawn"] = {"pursuer": [0, 0, abs(big), 1]}
    path = tmp_path_factory.mktemp("maps") / "huge.json"
    path.write_text(json.dumps(data))
    with pytest.raises(InputError, match=r"huge\.json.*(obstacle 1|bounds|spawn\['pursuer'\]).*at most 1e\+06 m"):
        load_map(path)


@pytest.mark.parametrize("field", ["v_p", "v_e", "dt", "radius"])
@pytest.mark.parametrize("value", [1e308, 1e-308, MAX_MAGNITUDE * 2])
def test_game_parameters_beyond_the_domain_name_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        GameParams(**{field: value})
    with pytest.raises(InputError, match=field):
        EnvConfig(**{field: value})
    GameParams(**{field: MAX_MAGNITUDE if field != "dt" else MIN_MAGNITUDE})  # the edges belong to it


@pytest.mark.parametrize(("kw", "match"), [
    ({"n_rays": 10**9}, "n_rays must be <= 10000"), ({"n_corners": 10**6}, "n_corners must be <= 1000"),
    ({"n_pursuers": 10**6}, "n_pursuers must be <= 100"), ({"n_evaders": 101}, "n_evaders must be <= 100"),
])
def test_counts_that_would_allocate_for_minutes_are_errors(kw, match):
    with pytest.raises(InputError, match=match):
        EnvConfig(**kw)


def test_env_options_beyond_the_domain_name_the_key():
    env = TrackingEnv(map=validate_map("open", [SQUARE]))  # no bounds: nothing else would stop it
    with pytest.raises(ValueError, match=r"options\['evader_0'\] must be at most 1e\+06 m"):
        env.reset(seed=0, options={"evader_0": (1e300, 0.0)})
    env.reset(seed=0, options={"pursuer_0": (5.0, 5.0), "evader_0": (6.0, 5.0)})  # sane ones still pass
    batch = BatchTrackingEnv(4, map=validate_map("open", [SQUARE]))
    far = np.array([[5.0, 5.0], [5.0, 5.0], [-1e200, 0.0], [5.0, 5.0]])
    with pytest.raises(ValueError, match=r"options\['pursuer_0'\] in world 2 must be at most 1e\+06 m"):
        batch.reset(seed=0, options={"pursuer_0": far})


@settings(max_examples=25, deadline=None)
@given(big=beyond, which=st.sampled_from(["pursuer", "evader"]))
def test_the_solver_rejects_positions_beyond_the_domain(big, which):
    args = {"pursuer": (-1.0, -3.0), "evader": (0.4, 2.5), which: (big, 1.0)}
    with pytest.raises(ValueError, match=rf"^{which} must be at most 1e\+06"):
        solve(args["pursuer"], args["evader"], wedge_angle=math.pi / 2, v_e=0.8)
    rows = np.array([[-1.0, -3.0], [big, 1.0]])
    with pytest.raises(ValueError, match=r"pursuers\[1\] must be at most 1e\+06"):
        solve_grid(rows, np.array([0.4, 2.5]), wedge_angle=math.pi / 2, v_e=0.8)


@pytest.mark.parametrize("speed", ["v_p", "v_e"])
def test_the_solver_rejects_speeds_beyond_the_domain(speed):
    kw = {"v_p": 1.0, "v_e": 0.8, speed: 1e-300}
    with pytest.raises(ValueError, match=rf"{speed} must be in \[1e-06, 1e\+06\]"):
        solve((-1.0, -3.0), (0.4, 2.5), wedge_angle=math.pi / 2, **kw)


def test_random_maps_refuse_huge_rooms_and_counts():
    with pytest.raises(InputError, match=r"size must be a room side in m in \[8, 1e\+06\]"):
        load_map("random", size=1e300)
    with pytest.raises(InputError, match="n_obstacles must be <= 10,000"):
        load_map("random", n_obstacles=10**9)


def test_point_problem_names_outside_inside_and_huge():
    pillars = load_map("pillars")
    inside = np.asarray(pillars.obstacles[0]).mean(axis=0)
    assert point_problem(pillars, (0.5, 0.5)) is None
    assert "outside the map 'pillars'" in point_problem(pillars, (-100.0, 5.0))
    assert "inside obstacle 0" in point_problem(pillars, tuple(inside))
    assert "at most 1e+06 m" in point_problem(pillars, (1e308, 0.0))


@pytest.mark.parametrize("argv", [
    ["partition", "--only", "strategy", "--resolution", "6", "--extent", "1e308"],
    ["partition", "--only", "strategy", "--resolution", "6", "--vp", "1e308"],
    ["partition", "--only", "strategy", "--resolution", "6", "--ve", "1e-300"],
    ["fields", "--only", "field_distance", "--evader", "1e308", "1e308"],
    ["fields", "--only", "field_distance", "--evader", "-100", "5"],
    ["fields", "--only", "field_distance", "--ve", "1e300"],
    ["stress", "--episodes", "2", "--speed-ratio", "1e308"],
])
def test_flags_beyond_the_domain_are_one_error_line(tmp_path, capsys, argv):
    out = tmp_path / "out"
    argv = argv[:1] + (["--out", str(out)] if argv[0] != "stress" else []) + argv[1:]
    assert cli_main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "error:" in err, err
    assert not out.exists() or not any(out.iterdir())  # nothing half-written


def _scaled_pillars(k: float):
    base = load_map("pillars")
    return validate_map("pillars-scaled", [(np.asarray(p) * k).tolist() for p in base.obstacles],
                        [b * k for b in base.bounds],
                        spawn={r: [v * k for v in b] for r, b in (base.spawn or {}).items()} or None)


@pytest.mark.parametrize("pursuer", ["corner", "field-time"])
def test_a_map_at_the_edge_of_the_domain_plays_the_same_episodes(pursuer):
    """Pillars scaled by 5e4 (its largest coordinate 1e6 m, speeds and radius scaled alike) gives
    the episodes of the 20 m map, step for step, with no float warning: the tolerances scale with
    the map, so the domain's upper edge is usable, not just accepted."""
    def episodes(k: float) -> list[tuple[int, str]]:
        kw = {"map": _scaled_pillars(k), "v_p": 1.0 * k, "v_e": 0.8 * k, "radius": 0.1 * k, "max_cycles": 200}
        lineup = {"pursuer_0": pursuer, "evader_0": "tangent"}
        return [(r.steps, r.winner) for r in play(lineup, range(2), env_kwargs=kw)]

    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        big = episodes(MAX_MAGNITUDE / 20.0)
    assert big == episodes(1.0)
