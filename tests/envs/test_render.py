"""Rendering draws the scene (not a blank frame) headlessly, and `vistrack render` writes a GIF."""

from __future__ import annotations

import numpy as np
import pytest

from vistrack.envs import render as rnd
from vistrack.envs.tracking import TrackingEnv


def colour_pixels(frame: np.ndarray, colour: tuple[int, int, int]) -> int:
    return int(np.all(frame == np.array(colour, dtype=np.uint8), axis=2).sum())


def test_rgb_frame_shows_obstacles_agents_shadow_and_los():
    env = TrackingEnv(map="pillars", render_mode="rgb_array")
    env.reset(seed=0, options={"pursuer": (1.0, 1.0), "evader": (18.0, 2.0)})
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.shape == (640, 640, 3)
    assert colour_pixels(frame, rnd.OBSTACLE) > 1000
    assert colour_pixels(frame, rnd.PURSUER) > 10 and colour_pixels(frame, rnd.EVADER) > 10
    assert colour_pixels(frame, rnd.SEEN) > 100               # the sight line, (1, 1) to (18, 2)
    assert colour_pixels(frame, rnd.BACKGROUND) > 1000
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 5    # shadow blend, trails, ...
    for _ in range(5):
        env.step({"pursuer_0": np.array([0.0, 1.0]), "evader_0": np.array([0.0, 1.0])})
    moved = env.render()
    assert not np.array_equal(moved, frame)
    env.close()


def test_frame_after_escape_marks_the_break():
    env = TrackingEnv(map="corner", render_mode="rgb_array")
    env.reset(options={"pursuer": (-2.0, -3.0), "evader": (1.0, 3.0)})
    while env.agents:
        env.step({"pursuer_0": np.zeros(2), "evader_0": np.array([0.0, -1.0])})
    frame = env.render()
    assert colour_pixels(frame, rnd.BROKEN) > 50   # red sight line and the cross


def test_human_mode_returns_none_and_no_mode_warns():
    env = TrackingEnv(map="corner", render_mode="human")
    env.reset(seed=0)
    assert env.render() is None
    env.close()
    plain = TrackingEnv(map="corner")
    plain.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode"):
        assert plain.render() is None


def test_render_command_writes_a_gif(tmp_path, capsys):
    import imageio.v2 as imageio

    from vistrack.baselines.cli import main

    out = tmp_path / "ep.gif"
    assert main(["render", "--map", "office", "--seed", "1", "--max-cycles", "30", "--out", str(out)]) == 0
    frames = imageio.mimread(out)
    assert len(frames) >= 2 and frames[0].shape[:2] == (448, 640)
    text = capsys.readouterr().out.strip()
    assert str(out) in text and text.endswith(("winner pursuer", "winner evader"))  # the name, not the code
    assert main(["render", "--out", str(tmp_path / "ep.avi")]) == 2
    assert main(["render", "--pursuer", "nobody", "--out", str(out)]) == 2


def test_render_command_writes_an_mp4(tmp_path):
    pytest.importorskip("imageio_ffmpeg")
    from vistrack.baselines.cli import main

    out = tmp_path / "ep.mp4"
    assert main(["render", "--map", "corner", "--max-cycles", "20", "--stride", "1", "--out", str(out)]) == 0
    assert out.stat().st_size > 1000 and out.read_bytes()[4:8] == b"ftyp"  # an MP4 container


def test_render_accepts_and_ignores_a_mode_argument():
    """RLlib's ParallelPettingZooEnv calls env.render(mode); the constructor's mode decides."""
    env = TrackingEnv(map="corner", render_mode="rgb_array")
    env.reset(seed=0)
    plain = env.render()
    for frame in (env.render("rgb_array"), env.render("human"), env.render(mode="rgb_array")):
        assert np.array_equal(frame, plain)
    env.close()


def test_render_before_reset_raises():
    env = TrackingEnv(map="corner", render_mode="rgb_array")
    with pytest.raises(RuntimeError, match=r"render\(\) before reset\(\)"):
        env.render()
