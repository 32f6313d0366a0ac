"""Episode GIFs: replay a stored episode row and draw it as a small looping GIF with PIL.

Frame: the map's view box (`vistrack.envs.maps.view_box`) scaled to `width` px on its
longer side, y up. Drawn as the env's own renderer draws it (its colours,
`vistrack.envs.render`): the region hidden from the pursuers (grey, darker where hidden
from several), obstacles, the walls, the trails so far, the line of sight (green while
seeing, red once broken), pursuers (blue), the evader (red) and a cross where LOS broke;
a caption strip on top (the caption wrapped at word boundaries onto as many lines as the
width needs, never cut). Frames are palette images drawn directly at the GIF's size (no
resampling, no colour quantisation), which is what makes a GIF per matchup affordable:
measured by `scripts/bench_report.py` on the 2-core machine under load, 7–9 ms per frame
against 47–61 ms for its peer, the env's own pygame frame downscaled and quantised with PIL
(the same 39 frames of a 600-step episode on `random`: 5.4–8.7x in two runs).

Episodes are deterministic given (matchup, map, seed), so `replay` reproduces the recorded
episode from the row's seed and start positions; it reports whether the replay ended as
the row says (it does not when the code changed since the run: the config hash covers the
code, so the report says so instead of showing another episode as this one).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from vistrack.envs.render import BACKGROUND, BROKEN, EVADER, OBSTACLE, PURSUER, SEEN, SHADOW, WALL
from vistrack.envs.state import TrackingMap

CAPTION_PX = 14  # px: one line of the caption strip above the scene
TRAIL_FADE = 0.55  # trails: each colour moved this far towards white
TEXT = (0, 0, 0)
STRIP = (255, 255, 255)


@dataclass(frozen=True)
class Replay:
    """One replayed episode.

    Attributes:
        positions: (steps + 1, agents, 2) positions (m) after 0, 1, ..., steps steps; the last
            is where the episode ended (for an evader win, the positions where LOS broke).
        seen: (steps + 1, pursuers) bool, whether each pursuer saw the evader then.
        n_pursuers: pursuers come first in `positions`, the evader last.
        radius: agent radius (m).
        steps: steps after which LOS still held (the row's `steps`).
        winner: "evader" or "pursuer".
        matches: the replay ended as the row says (same steps and winner).
    """

    positions: np.ndarray
    seen: np.ndarray
    n_pursuers: int
    radius: float
    steps: int
    winner: str
    matches: bool


def replay(row: Mapping[str, Any], env_kwargs: Mapping[str, Any], lineup: Mapping[str, str]) -> Replay:
    """Play a stored episode again from its seed and start positions.

    Args:
        row: the episode's row (seed, start, steps, winner).
        env_kwargs: the map's `TrackingEnv` kwargs.
        lineup: agent id -> registry name or model path.
    """
    from vistrack.envs.infos import WINNER_NAMES, WINNER_NONE
    from vistrack.envs.tracking import TrackingEnv
    from vistrack.policies.play import build_lineup

    env = TrackingEnv(**dict(env_kwargs))
    try:
        policies = build_lineup(dict(lineup), env.possible_agents)
        seed = int(row["seed"])
        for p in policies.values():
            p.reset(seed=seed)
        obs, _ = env.reset(seed=seed, options={a: tuple(v) for a, v in row["start"].items()})
        agents = list(env.possible_agents)
        n = sum(a.startswith("pursuer") for a in agents)
        state = env.world_state()
        pos, seen = [_positions(state, agents)], [_seen(state, agents[:n])]
        winner = WINNER_NONE
        while winner == WINNER_NONE:
            obs, _, _, _, infos = env.step({a: policies[a].act(obs[a], state) for a in env.agents})
            state = env.world_state()
            pos.append(_positions(state, agents))
            seen.append(_seen(state, agents[:n]))
            winner = next(iter(infos.values()))["winner"]
        name = WINNER_NAMES[winner]
        steps = len(pos) - 1 - (name == "evader")  # the step that broke LOS does not count
        matches = steps == int(row["steps"]) and name == row["winner"]
        return Replay(np.stack(pos), np.stack(seen), n, float(env.config.radius), steps, name, matches)
    finally:
        env.close()


def _positions(state: Any, agents: Sequence[str]) -> np.ndarray:
    return np.array([state.positions[a] for a in agents], dtype=np.float64)


def _seen(state: Any, pursuers: Sequence[str]) -> np.ndarray:
    return np.array([bool(state.visible[a]) for a in pursuers])


def _faded(colour: tuple[int, int, int]) -> tuple[int, int, int]:
    return tuple(int(c + TRAIL_FADE * (255 - c)) for c in colour)  # type: ignore[return-value]


def _shade(level: int, n: int) -> tuple[int, int, int]:
    """Background darkened towards SHADOW: hidden from `level` of `n` pursuers."""
    a = (170 / 255) * level / max(n, 1)  # the env's renderer: alpha 170 split over the pursuers
    return tuple(round(b + a * (s - b)) for b, s in zip(BACKGROUND, SHADOW, strict=True))  # type: ignore[return-value]


class _Canvas:
    """Palette drawing of one map at a fixed size (see the module docstring)."""

    def __init__(self, tmap: TrackingMap, box: tuple[float, float, float, float], width: int,
                 n_pursuers: int, caption: str = "") -> None:
        x0, y0, x1, y1 = box
        self.x0, self.y1 = x0, y1
        self.s = width / max(x1 - x0, y1 - y0)
        self.w = max(1, round((x1 - x0) * self.s))
        self.h = max(1, round((y1 - y0) * self.s))
        self.lines = wrap(caption, self.w - 6) if caption else []
        self.top = CAPTION_PX * len(self.lines)
        self.far = 4.0 * max(x1 - x0, y1 - y0)
        self.map = tmap
        self.n = n_pursuers
        colours = [BACKGROUND, OBSTACLE, WALL, PURSUER, EVADER, SEEN, BROKEN, _faded(PURSUER), _faded(EVADER),
                   TEXT, STRIP] + [_shade(k, n_pursuers) for k in range(1, n_pursuers + 1)]
        self.index = {c: i for i, c in enumerate(colours)}
        self.palette = [v for c in colours for v in c]

    def px(self, p: np.ndarray) -> list[tuple[float, float]]:
        """(k, 2) world points -> pixel points."""
        q = np.atleast_2d(p)
        return [((x - self.x0) * self.s, (self.y1 - y) * self.s + self.top) for x, y in q]

    def _shadow_mask(self, viewer: np.ndarray) -> Any:
        from PIL import Image, ImageDraw

        mask = Image.new("L", (self.w, self.h + self.top), 0)  # 1 inside the shadow
        draw = ImageDraw.Draw(mask)
        for poly in self.map.obstacles:
            p, q = poly, np.roll(poly, -1, axis=0)
            dp, dq = p - viewer, q - viewer
            fp = p + dp * (self.far / np.maximum(np.hypot(dp[:, 0], dp[:, 1]), 1e-9))[:, None]
            fq = q + dq * (self.far / np.maximum(np.hypot(dq[:, 0], dq[:, 1]), 1e-9))[:, None]
            for k in range(len(p)):
                draw.polygon(self.px(np.stack([p[k], q[k], fq[k], fp[k]])), fill=1)
        return mask

    def frame(self, rep: Replay, k: int) -> Any:
        """The palette image of `rep` after `k` steps."""
        from PIL import Image, ImageChops, ImageDraw

        c = self.index
        img = Image.new("P", (self.w, self.h + self.top), c[BACKGROUND])
        img.putpalette(self.palette)
        pos = rep.positions[k]
        if self.n:
            count = Image.new("L", img.size, 0)
            for viewer in pos[:self.n]:
                count = ImageChops.add(count, self._shadow_mask(viewer))
            for level in range(1, self.n + 1):
                img.paste(c[_shade(level, self.n)], mask=count.point(lambda v, lv=level: 255 * (v == lv)))
        draw = ImageDraw.Draw(img)
        for poly in self.map.obstacles:
            draw.polygon(self.px(poly), fill=c[OBSTACLE])
        if self.map.bounds is not None:
            bx0, by0, bx1, by1 = self.map.bounds
            (ax, ay), (bx, by) = self.px(np.array([[bx0, by1], [bx1, by0]]))
            draw.rectangle([ax, ay, bx - 1, by - 1], outline=c[WALL], width=2)
        colours = [PURSUER] * self.n + [EVADER]
        if k > 0:
            for i, colour in enumerate(colours):
                draw.line(self.px(rep.positions[:k + 1, i]), fill=c[_faded(colour)], width=2)
        broken = k == len(rep.positions) - 1 and rep.winner == "evader"
        ev = self.px(pos[self.n])[0]
        for i in range(self.n):
            seen = bool(rep.seen[k, i]) and not broken
            draw.line([self.px(pos[i])[0], ev], fill=c[SEEN if seen else BROKEN], width=2)
        r = max(4.0, rep.radius * self.s)  # px: visible even when the disc is tiny
        for i, colour in enumerate(colours):
            (x, y), = self.px(pos[i])
            draw.ellipse([x - r, y - r, x + r, y + r], fill=c[colour])
        if broken:
            (x, y), = self.px(pos[self.n])
            d = r + 3
            draw.line([x - d, y - d, x + d, y + d], fill=c[BROKEN], width=2)
            draw.line([x - d, y + d, x + d, y - d], fill=c[BROKEN], width=2)
        if self.top:
            draw.rectangle([0, 0, self.w, self.top - 1], fill=c[STRIP])
            for i, line in enumerate(self.lines):
                draw.text((3, 1 + i * CAPTION_PX), line, fill=c[TEXT])
        return img


def wrap(text: str, width: float) -> list[str]:
    """`text` in lines of at most `width` px in the caption font, broken at spaces (a word
    wider than `width` alone on its line)."""
    from PIL import Image, ImageDraw

    draw = ImageDraw.Draw(Image.new("P", (1, 1)))
    lines: list[str] = []
    for word in text.split():
        if lines and draw.textlength(f"{lines[-1]} {word}") <= width:
            lines[-1] = f"{lines[-1]} {word}"
        else:
            lines.append(word)
    return lines


def frame_steps(steps_played: int, max_frames: int) -> list[int]:
    """The steps drawn: every k-th of 0..steps_played, at most `max_frames` of them, the last always."""
    every = max(1, math.ceil((steps_played + 1) / max(1, max_frames - 1)))
    ks = list(range(0, steps_played + 1, every))
    return ks if ks[-1] == steps_played else [*ks, steps_played]


def write_gif(rep: Replay, tmap: TrackingMap, path: str | os.PathLike[str], *, caption: str = "",
              width: int = 320, max_frames: int = 48, fps: float = 12.0, hold_s: float = 1.5) -> int:
    """Draw a replay as a looping GIF; returns the file size in bytes.

    Args:
        rep: the replayed episode.
        tmap: its map.
        path: output file.
        caption: text on a strip above the scene (wrapped to the width).
        width: px along the view box's longer side.
        max_frames: frames drawn (evenly spaced steps, the last one always).
        fps: playback frames per second.
        hold_s: how long the last frame stays before the loop restarts (s).
    """
    from vistrack.envs.maps import view_box

    canvas = _Canvas(tmap, view_box(tmap), width, rep.n_pursuers, caption)
    ks = frame_steps(len(rep.positions) - 1, max_frames)
    frames = [canvas.frame(rep, k) for k in ks]
    durations = [round(1000 / fps)] * (len(frames) - 1) + [round(1000 * hold_s)]
    path = Path(path)
    frames[0].save(path, save_all=True, append_images=frames[1:], duration=durations, loop=0,
                   optimize=False, disposal=1)
    return path.stat().st_size
