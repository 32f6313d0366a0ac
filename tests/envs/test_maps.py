"""Maps: built-ins (the corner frame exactly), JSON round trip, validation errors, convex pieces."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import shapely
from shapely.geometry import Polygon

from vistrack.envs import maps
from vistrack.envs.errors import InputError
from vistrack.envs.maps import load_map


@pytest.mark.parametrize("theta", [0.3, math.pi / 4, 1.0, math.pi / 2, 2.0, 2.5, 3.0])
def test_corner_map_is_the_solver_frame(theta):
    m = load_map("corner", wedge_angle=theta)
    poly = m.obstacles[0]
    assert len(m.obstacles) == 1 and m.params == {"wedge_angle": theta}
    assert tuple(poly[0]) == (0.0, 0.0)                      # vertex at the origin
    assert poly[-1][1] == 0.0 and poly[-1][0] > 10.0          # edge to the previous vertex along +x
    ang = math.atan2(poly[1][1], poly[1][0])                  # edge to the next vertex along -theta
    assert ang == pytest.approx(-theta, abs=1e-12)
    assert maps.signed_area(poly) > 0                         # CCW
    # inside the bounds the obstacle is exactly the wedge of polar angles [-theta, 0]
    pts = np.random.default_rng(0).uniform(-10, 10, (4000, 2))
    ang = np.arctan2(pts[:, 1], pts[:, 0])
    in_wedge = (ang <= 0) & (ang >= -theta)
    np.testing.assert_array_equal(shapely.contains_xy(Polygon(poly), pts[:, 0], pts[:, 1]), in_wedge)
    assert maps.convex_vertex_mask(poly)[0]


def test_corner_map_matches_solver_corner():
    corner_mod = pytest.importorskip("vistrack.policies.corner")
    poly = load_map("corner", wedge_angle=1.2).obstacles[0]
    c = corner_mod.Corner.from_polygon(poly, 0)
    assert c.wedge_angle == pytest.approx(1.2, abs=1e-12)
    pts = np.array([[3.0, 4.0], [-2.0, 0.5]])
    np.testing.assert_allclose(c.to_local(pts), pts, atol=1e-12)  # identity: the world frame is local


def test_builtins():
    assert maps.builtin_names() == ["corner", "office", "pillars", "random"]
    pillars = load_map("pillars")
    assert len(pillars.obstacles) == 5 and sum(len(p) for p in pillars.obstacles) == 19
    assert all(maps.is_convex(p) for p in pillars.obstacles)
    office = load_map("office")
    assert sum(not maps.is_convex(p) for p in office.obstacles) >= 3
    a, b, c = load_map("random", map_seed=4), load_map("random", map_seed=4), load_map("random", map_seed=5)
    assert all(np.array_equal(p, q) for p, q in zip(a.obstacles, b.obstacles, strict=True))
    assert a.name == "random-4" and not np.array_equal(a.obstacles[0], c.obstacles[0])
    assert len(load_map("random", map_seed=1, n_obstacles=9).obstacles) == 9
    assert load_map("random", n_obstacles=0).obstacles == ()


@pytest.mark.parametrize("name", ["pillars", "office", "random"])
def test_convex_pieces_tile_each_obstacle(name):
    for poly in load_map(name).obstacles:
        pieces = maps.convex_pieces(poly)
        assert all(maps.is_convex(p) and maps.signed_area(p) > 0 for p in pieces)
        union = shapely.union_all([Polygon(p) for p in pieces])
        assert union.symmetric_difference(Polygon(poly)).area < 1e-9
        assert sum(Polygon(p).area for p in pieces) == pytest.approx(Polygon(poly).area, rel=1e-12)


def test_json_round_trip(tmp_path):
    m = load_map("office")
    path = tmp_path / "office.json"
    maps.save_map(m, path)
    back = load_map(path)
    assert back.name == "office" and back.bounds == m.bounds
    assert all(np.array_equal(p, q) for p, q in zip(back.obstacles, m.obstacles, strict=True))
    cw = {"name": "cw", "bounds": None, "obstacles": [[[0, 0], [0, 1], [1, 1], [1, 0], [0, 0]]],
          "spawn": {"evader": [-3, -3, -2, -2]}}
    path.write_text(json.dumps(cw))
    got = load_map(str(path))
    assert len(got.obstacles[0]) == 4 and maps.signed_area(got.obstacles[0]) > 0  # closed, CW -> CCW
    assert got.bounds is None and maps.view_box(got)[0] < -3


SQUARE = [[0, 0], [1, 0], [1, 1], [0, 1]]


@pytest.mark.parametrize(("data", "match"), [
    ({"name": "x", "obstacles": [[[0, 0], [1, 0]]]}, "obstacle 0: needs at least 3 vertices"),
    ({"name": "x", "obstacles": [SQUARE, [[0, 0], [2, 2], [2, 0], [0, 2]]]}, "obstacle 1: not a simple"),
    ({"name": "x", "obstacles": [[[0, 0], [1, "a"], [1, 1]]]}, "obstacle 0: must be a list"),
    ({"name": "x", "obstacles": [[[0, 0], [1, float("nan")], [1, 1]]]}, "obstacle 0: coordinates must"),
    ({"name": "x", "obstacles": [SQUARE, [[0.5, 0.5], [3, 0.5], [3, 3]]]}, "obstacles 0 and 1 overlap"),
    ({"name": "x", "obstacles": [SQUARE, [[1, 0], [2, 0], [2, 1], [1, 1]]]}, "0 and 1 overlap or touch"),
    ({"name": "x", "obstacles": [[[0, 0], [1, 0], [2, 0]]]}, "obstacle 0: (zero area|not a simple)"),
    ({"name": "x", "obstacles": [SQUARE, [[0, 0], [0, 0], [1, 1]]]}, "obstacle 1: repeated"),
    ({"name": "x", "bounds": [0, 0, -1, 5], "obstacles": []}, "bounds must be 4 finite"),
    ({"name": "x", "bounds": [0, 0, 5, 5], "obstacles": [[[7, 7], [8, 7], [8, 8]]]}, "entirely outside"),
    ({"name": "x", "bounds": [0, 0, 5, 5], "obstacles": [], "spawn": {"pursuer": [1, 1, 6, 2]}},
     "not inside the bounds"),
    ({"name": "x", "obstacles": [], "spawn": {"cop": [1, 1, 2, 2]}}, "spawn key 'cop'"),
    ({"name": "x", "obstacles": [], "colour": "red"}, "unknown map keys"),
    ({"obstacles": []}, "missing key 'name'"),
    ([1, 2], "must be a JSON object"),
], ids=["two-vertices", "bow-tie", "not-numbers", "nan", "overlap", "touch", "collinear", "repeat",
        "bad-bounds", "outside", "spawn-out", "spawn-key", "extra-key", "no-name", "not-object"])
def test_bad_map_files_name_file_index_and_problem(tmp_path, data, match):
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    with pytest.raises(ValueError, match=match) as err:
        load_map(path)
    assert "bad.json" in str(err.value)


def test_load_map_errors(tmp_path):
    with pytest.raises(ValueError, match="unknown map 'nowhere'.*corner"):
        load_map("nowhere")
    with pytest.raises(InputError, match="missing.json' does not exist"):
        load_map(tmp_path / "missing.json")
    (tmp_path / "broken.json").write_text("{not json")
    with pytest.raises(InputError, match="broken.json.*invalid JSON"):
        load_map(tmp_path / "broken.json")
    (tmp_path / "folder.json").mkdir()
    with pytest.raises(InputError, match="folder.json' is a directory, not a file"):
        load_map(tmp_path / "folder.json")
    (tmp_path / "latin1.json").write_bytes('{"name": "caf\u00e9", "obstacles": []}'.encode("latin-1"))
    with pytest.raises(InputError, match=r"latin1.json' is not UTF-8 text \(byte 0xe9 on line 1\)"):
        load_map(tmp_path / "latin1.json")
    (tmp_path / "deep.json").write_text('{"name": "d", "obstacles": ' + "[" * 100_000 + "]" * 100_000 + "}")
    with pytest.raises(InputError, match="deep.json': JSON nested too deeply"):
        load_map(tmp_path / "deep.json")
    (tmp_path / "params.json").write_text('{"name": "p", "obstacles": [], "params": "x"}')
    with pytest.raises(InputError, match="params.json': params must map names to values, got 'x'"):
        load_map(tmp_path / "params.json")
    with pytest.raises(InputError, match="map 'corner': .*float"):
        load_map("corner", wedge_angle=[1.0])
    with pytest.raises(ValueError, match="takes params"):
        load_map("pillars", wedge_angle=1.0)
    with pytest.raises(ValueError, match="wedge_angle"):
        load_map("corner", wedge_angle=math.pi)
    with pytest.raises(ValueError, match="map_seed"):
        load_map("random", map_seed=-1)
    with pytest.raises(ValueError, match="map must be"):
        load_map(3.0)
