"""The pursuit-field figures: written, not blank, small; the command's bad input."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from vistrack.baselines.cli import main
from vistrack.baselines.figures.pursuit_fields import FIGURES, FieldScene, trajectory_runs, write_figures
from vistrack.envs.params import GameParams


def test_figures_written(tmp_path):
    scene = FieldScene(arrows=8, game=GameParams(dt=0.1, max_cycles=60))
    paths = write_figures(scene, tmp_path)
    assert [p.name for p in paths] == [f"{n}.png" for n in FIGURES]
    for p in paths:
        img = np.asarray(Image.open(p).convert("L"), dtype=float)
        assert img.std() > 10  # not blank
        assert p.stat().st_size < 150_000


def test_trajectory_runs_share_the_start_and_the_path():
    runs = trajectory_runs(FieldScene(game=GameParams(dt=0.1, max_cycles=40)))
    assert set(runs) == {"time", "distance"}
    a, b = runs["time"], runs["distance"]
    assert a.start == b.start
    n = min(a.steps, b.steps) + 1
    assert a.trajectory["evader_0"][:n] == pytest.approx(b.trajectory["evader_0"][:n])  # the scripted path


@pytest.mark.parametrize("argv, match", [(["--only", "nope"], "--only"), (["--map", "moon"], "--map"),
                                         (["--ve", "-1"], "--ve")], ids=["only", "map", "ve"])
def test_command_bad_input(argv, match, capsys, tmp_path):
    assert main(["fields", "--out", str(tmp_path), *argv]) == 2
    assert match in capsys.readouterr().err


@pytest.mark.parametrize("map_name", ["corner", "office", "random"])
def test_other_maps_take_their_scene_from_the_map(map_name):
    """Off pillars the hand-picked points would lie in walls or outside the map (they did on
    `corner` and `office`): the scene comes from the map's own seeded start and path."""
    from vistrack.envs.maps import load_map
    from vistrack.envs.maps.validation import point_problem
    from vistrack.envs.visibility import line_of_sight

    scene = FieldScene(map_name=map_name, game=GameParams(dt=0.1, max_cycles=20))
    tmap = load_map(map_name)
    for xy in (scene.evader, scene.pursuer, scene.evader_start, *scene.waypoints):
        assert point_problem(tmap, xy) is None, xy
    assert line_of_sight(scene.pursuer, scene.evader_start, tmap.occluders)  # a start the env would draw
    assert FieldScene(map_name=map_name, game=GameParams(dt=0.1, max_cycles=20)) == scene  # seeded
    runs = trajectory_runs(scene)
    assert all(r.steps > 0 for r in runs.values())


def test_pillars_keeps_the_docs_scene():
    from vistrack.baselines.figures.pursuit_fields import PILLARS_SCENE

    scene = FieldScene()
    assert {k: getattr(scene, k) for k in PILLARS_SCENE} == PILLARS_SCENE
    assert FieldScene(evader=(2.0, 18.0)).pursuer == PILLARS_SCENE["pursuer"]  # one point given, the rest kept


@pytest.mark.parametrize("field, xy", [("evader", (8.0, 8.0)), ("pursuer", (-5.0, 3.0)), ("evader_start", (50.0, 1.0))])
def test_scene_refuses_a_point_no_agent_can_hold(field, xy):
    from vistrack.envs.errors import InputError

    with pytest.raises(InputError, match=f"FieldScene.{field}"):
        FieldScene(**{field: xy})  # (8, 8) is inside pillars' pentagon; the others outside the map


def test_command_takes_a_map_file_and_writes_beside_the_docs(tmp_path, monkeypatch):
    """A JSON map file works as `--map`; off pillars the default folder is runs/fields/MAP, so
    the docs' pillars figures are never overwritten by another map's."""
    from vistrack.envs.maps import load_map, save_map

    save_map(load_map("office"), tmp_path / "my_office.json")
    monkeypatch.chdir(tmp_path)
    assert main(["fields", "--map", "my_office.json", "--only", "field_distance", "--arrows", "4"]) == 0
    assert (tmp_path / "runs" / "fields" / "my_office" / "field_distance.png").is_file()
    assert not (tmp_path / "docs").exists()
