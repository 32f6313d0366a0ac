"""Tournament maps: T* only on corner-game maps (by geometry), unplayable maps refused at load time."""

from __future__ import annotations

import math

import pytest

from tests.envs.map_fixtures import moved_corner  # tests/envs helper module
from vistrack.baselines.tournament import tournament_config as tconfig
from vistrack.baselines.tournament.runner import run_tournament
from vistrack.baselines.tournament.store import RESULTS, read_rows
from vistrack.envs.maps import save_map, validate_map


def test_params_alone_give_no_t_star_in_a_tournament(tmp_path):
    fake = validate_map("fake", [], (-10, -10, 10, 10), params={"wedge_angle": math.pi / 2})
    save_map(fake, tmp_path / "fake.json")
    moved, _, _ = moved_corner(60, 0.9, (3.0, -2.0))
    save_map(moved, tmp_path / "moved.json")
    raw = {"episodes": 2, "dt": 0.1, "max_cycles": 20, "workers": 1, "gifs": 0,
           "policies": {"pursuers": ["greedy"], "evaders": ["random"]},
           "maps": [{"name": str(tmp_path / "fake.json")}, {"name": str(tmp_path / "moved.json")}]}
    run_tournament(tconfig.from_dict(raw), tmp_path / "out", progress=False)
    rows = read_rows(tmp_path / "out" / RESULTS)
    assert {r["map"] for r in rows} == {"fake", "moved"}
    assert all(r["t_star"] is None and r["ratio"] is None for r in rows if r["map"] == "fake")
    assert all(r["t_star"] is not None for r in rows if r["map"] == "moved")
    bad = {**raw, "maps": [{"name": str(tmp_path / "fake.json"), "starts": "finite"}]}
    with pytest.raises(ValueError, match="needs a corner-game map"):
        tconfig.from_dict(bad)
