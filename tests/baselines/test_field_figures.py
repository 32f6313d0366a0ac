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
