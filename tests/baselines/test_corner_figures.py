"""`vistrack partition` and the corner figures: files written, pictures not blank, colours where
the paper puts them, example geometry (tangency, terminal line), and bad flags named.

The examples are solved once per module (the scalar class-2 solver takes seconds).
"""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from matplotlib import colors
from matplotlib.backends.backend_agg import FigureCanvasAgg
from PIL import Image

from vistrack.baselines.cli import main as cli_main
from vistrack.baselines.figures import corner_figures
from vistrack.baselines.figures import corner_partition as cf
from vistrack.baselines.figures.corner_examples import (
    on_terminal_line,
    pick_example,
    tangency_curve,
    tangent_angle,
    trajectory_figure,
)

REPO = Path(__file__).resolve().parents[2]
RIGHT = math.pi / 2
SCENE = cf.CornerScene(RIGHT, 1.0, 0.8, (0.4, 2.5), (-2.0, -2.5), extent=5.0, resolution=48)


def rgb_at(fig, ax, xy) -> np.ndarray:
    """RGB (0-1) of the rendered figure at data point xy."""
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    img = np.asarray(canvas.buffer_rgba())[..., :3] / 255.0
    x, y = ax.transData.transform(xy)
    return img[round(img.shape[0] - y), round(x)]


def near(rgb, colour, tol=0.02) -> bool:
    return bool(np.all(np.abs(np.asarray(rgb) - np.asarray(colors.to_rgb(colour))) < tol))


@pytest.fixture(scope="module")
def grid():
    return SCENE.evader_grid()


@pytest.fixture(scope="module")
def examples(grid):
    return {name: pick_example(SCENE, grid, name) for name in ("class1", "class2")}


def test_command_writes_every_figure(tmp_path, capsys):
    assert cli_main(["partition", "--out", str(tmp_path), "--resolution", "24"]) == 0
    printed = capsys.readouterr().out.split()
    expected = [str(tmp_path / f"corner_{name}.png") for name in cf.FIGURES]
    assert printed == expected
    for path in expected:
        img = np.asarray(Image.open(path).convert("L"), dtype=float)
        assert img.shape[0] > 300 and img.shape[1] > 300, path
        assert img.std() > 20, f"{path} looks blank (pixel std {img.std():.1f})"


def test_only_and_flags_change_the_picture(tmp_path, capsys):
    a, b = tmp_path / "a", tmp_path / "b"
    assert cli_main(["partition", "--out", str(a), "--resolution", "16", "--only", "strategy"]) == 0
    assert cli_main(["partition", "--out", str(b), "--resolution", "16", "--only", "strategy,pursuer_partition",
                     "--wedge-deg", "60", "--ve", "1.2", "--evader", "-1", "2", "--pursuer", "3", "1.3"]) == 0
    assert sorted(p.name for p in a.iterdir()) == ["corner_strategy.png"]
    assert sorted(p.name for p in b.iterdir()) == ["corner_pursuer_partition.png", "corner_strategy.png"]
    pa = np.asarray(Image.open(a / "corner_strategy.png").convert("RGB"), dtype=float)
    pb = np.asarray(Image.open(b / "corner_strategy.png").convert("RGB"), dtype=float)
    assert pa.shape == pb.shape and np.abs(pa - pb).mean() > 1.0


@pytest.mark.parametrize(("argv", "flag"), [
    (["--wedge-deg", "200"], "--wedge-deg"),
    (["--wedge-deg", "0"], "--wedge-deg"),
    (["--ve", "-1"], "--ve"),
    (["--vp", "0"], "--vp"),
    (["--extent", "-2"], "--extent"),
    (["--resolution", "1"], "--resolution"),
    (["--evader", "1", "-1"], "--evader"),
    (["--pursuer", "2", "-0.5"], "--pursuer"),
    (["--evader", "9", "1"], "--evader"),
    (["--only", "strategy,bogus"], "--only"),
    (["--class2-pursuer", "-2", "2", "--only", "class2"], "--class2-pursuer"),  # in S*: not class 2
], ids=["wedge-200", "wedge-0", "ve-negative", "vp-zero", "extent", "resolution", "evader-in-obstacle",
        "pursuer-in-obstacle", "evader-out-of-view", "only-unknown", "class2-pursuer-wrong-class"])
def test_bad_flags_exit_2_naming_the_flag(tmp_path, capsys, argv, flag):
    assert cli_main(["partition", "--out", str(tmp_path), "--resolution", "8", *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("vistrack partition: error: ") and flag in err, err
    assert "Traceback" not in err and not list(tmp_path.glob("*.png"))


def test_script_wrapper_runs_the_same_command():
    out = subprocess.run([sys.executable, str(REPO / "scripts" / "partition.py"), "--wedge-deg", "200"],
                         check=False, capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and "--wedge-deg" in out.stderr


def test_time_map_colours_follow_the_paper(grid):
    fig = cf.evader_partition_figure(SCENE, grid)
    ax = fig.axes[0]
    assert ax.get_xlabel() == "x" and ax.get_ylabel() == "y" and len(fig.axes) == 2  # + colour bar
    assert near(rgb_at(fig, ax, (-2.5, 2.5)), cf.INF_COLOUR)  # S*: the pursuer wins
    assert near(rgb_at(fig, ax, (-3.0, -1.0)), cf.INF_COLOUR)  # L, close to S*: it wins the race
    assert near(rgb_at(fig, ax, (-0.2, -4.0)), cf._TIME_CMAP(0.0))  # behind the evader's line of sight: hidden
    finite = rgb_at(fig, ax, (-3.0, -4.5))  # far down in L: class 1, finite time
    assert not near(finite, cf.INF_COLOUR, 0.1) and not near(finite, cf._TIME_CMAP(0.0), 0.1)
    obstacle = rgb_at(fig, ax, (2.5, -2.5))
    assert near(obstacle, cf.OBSTACLE_COLOUR, 0.1) or near(obstacle, "black", 0.1)


def test_strategy_legend_in_paper_order(grid):
    fig = cf.strategy_figure(SCENE, grid)
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert labels[:6] == list(cf.STRATEGY_LABELS) and labels[6] == "evader"
    for i, name in enumerate(cf.STRATEGIES):
        assert labels[i].startswith(f"{i + 1} ") and name.replace("_", " ")[:5] in labels[i].replace("_", " ")


def test_strategy_colours_sit_on_their_cells(grid):
    fig = cf.strategy_figure(SCENE, grid)
    ax = fig.axes[0]
    n = SCENE.resolution
    _, pts = SCENE.cell_centres()
    codes = np.pad(grid.code.reshape(n, n), 1, constant_values=-1)
    same = np.ones((n, n), bool)  # the cell and its 4 neighbours share a code
    for di, dj in ((0, 1), (1, 0), (2, 1), (1, 2)):
        same &= codes[di:di + n, dj:dj + n] == codes[1:-1, 1:-1]
    clear = same.ravel() & (np.min(np.abs(pts), axis=1) > 0.3) & (np.hypot(*(pts - (-4, 4)).T) > 1.0)
    for code, colour in enumerate(cf.STRATEGY_COLOURS[:5]):  # the obstacle is hatched: checked elsewhere
        cells = np.nonzero(clear & (grid.code == code))[0]
        assert len(cells), cf.STRATEGIES[code]
        assert near(rgb_at(fig, ax, pts[cells[len(cells) // 2]]), colour, 0.03), cf.STRATEGIES[code]


def test_vector_field_draws_unit_headings(grid):
    fig = cf.strategy_figure(SCENE, grid, quiver=True)
    quivers = [c for c in fig.axes[0].collections if c.__class__.__name__ == "Quiver"]
    assert len(quivers) == 1
    u, v = quivers[0].U, quivers[0].V
    assert len(u) > 50 and np.allclose(np.hypot(u, v), 1.0)


def test_class1_example_is_perpendicular_to_the_tangent_terminal_line(examples):
    sol = examples["class1"]
    assert sol.strategy == "class1" and 0 < sol.time < math.inf
    ang = float(tangent_angle(sol, sol.time, RIGHT, SCENE.v_e))
    normal = np.array([-math.sin(ang), math.cos(ang)])
    # The disc at T* touches l_f; the pursuer ends on l_f, having run perpendicular to it.
    assert abs(abs(normal @ sol.evader) - SCENE.v_e * sol.time) < 1e-6
    end = sol.position(sol.time)
    assert abs(normal @ end) < 1e-6 and end @ np.array([math.cos(ang), math.sin(ang)]) < 0
    run = end - sol.pursuer
    assert abs(run @ np.array([math.cos(ang), math.sin(ang)])) < 1e-6 * np.hypot(*run)


def test_class2_example_rides_the_switching_line(examples):
    sol = examples["class2"]
    assert sol.strategy == "class2" and 0 < sol.switch_time < sol.time < math.inf
    t1 = sol.switch_time
    ts = np.linspace(t1, sol.time, 50)
    riding = on_terminal_line(sol, ts, RIGHT, SCENE.v_e)
    assert riding[0] and not on_terminal_line(sol, np.array([0.5 * t1]), RIGHT, SCENE.v_e)[0]
    curve = tangency_curve(sol, RIGHT, SCENE.v_e)
    r = SCENE.v_e * np.linspace(0, sol.time, 200)[: len(curve)]
    assert np.allclose(np.hypot(*(curve - sol.evader).T), r, atol=1e-9)  # on the growing disc's rim
    fig = trajectory_figure(SCENE, sol)
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert any(lab.startswith("stage 1") and f"{t1:.3g}" in lab for lab in labels)
    assert any(lab.startswith("stage 2") for lab in labels) and "switching line l_T1" in labels
    assert any(lab.startswith("terminal line l_f") for lab in labels)


def test_missing_example_is_skipped_by_default_and_an_error_by_name(tmp_path, capsys):
    scene = cf.CornerScene(math.radians(135), 1.0, 0.8, *cf.default_players(math.radians(135)), resolution=24)
    written, skipped = corner_figures.write_figures(scene, tmp_path, ("class2",), skip_missing_examples=True)
    assert written == [] and "no class2 start" in skipped["class2"]
    assert cli_main(["partition", "--out", str(tmp_path), "--wedge-deg", "135", "--resolution", "24",
                     "--only", "class2"]) == 2
    assert "no class2 start" in capsys.readouterr().err and not list(tmp_path.glob("*.png"))


def test_default_players_are_in_u_and_l_for_every_wedge():
    for deg in (20, 45, 90, 135, 175):
        th = math.radians(deg)
        (xe, ye), (xp, yp) = cf.default_players(th)
        psi_e, psi_p = math.atan2(ye, xe) % (2 * math.pi), math.atan2(yp, xp) % (2 * math.pi)
        assert 0 < psi_e < math.pi - th and math.pi < psi_p < 2 * math.pi - th, deg


def test_no_example_of_a_class_is_a_clear_error():
    scene = cf.CornerScene(RIGHT, 1.0, 0.8, (-1.0, 2.0), (-2.0, -2.5), resolution=8)  # evader in S*
    grid = scene.evader_grid()
    assert not np.any((grid.code == 3) & np.isfinite(grid.time))
    with pytest.raises(ValueError, match="no class2 start"):
        pick_example(scene, grid, "class2")
