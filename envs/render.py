"""Drawing the tracking game with pygame (imported lazily: only rendering needs it).

Screen frame: the env's view box scaled to `WIDTH` px on its longer side, y up (pygame's y is
flipped). Drawn: the shadow of each pursuer (the region it cannot see, grey), obstacles, the
bounds, trails, the LOS segments (green while seeing, red once broken), pursuers (blue), the
evader (red) and, after termination, a cross where LOS broke. Headless runs need
``SDL_VIDEODRIVER=dummy`` only for "human" mode; "rgb_array" draws on an off-screen surface.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from vistrack.envs.state import TrackingMap

WIDTH = 640  # px along the longer side of the view box
BACKGROUND = (250, 250, 247)
SHADOW = (205, 205, 212)
OBSTACLE = (70, 74, 84)
WALL = (20, 20, 20)
PURSUER = (40, 90, 220)
EVADER = (220, 50, 40)
SEEN = (40, 170, 70)
BROKEN = (220, 50, 40)


class Renderer:
    """Draws frames of one map; `draw` returns an (H, W, 3) uint8 array, or None in human mode."""

    def __init__(self, tmap: TrackingMap, box: tuple[float, float, float, float], fps: int,
                 human: bool = False) -> None:
        import os

        os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
        import pygame

        self._pg = pygame
        self.map = tmap
        x0, y0, x1, y1 = box
        self._x0, self._y1 = x0, y1
        self._s = WIDTH / max(x1 - x0, y1 - y0)
        self.size = (max(1, round((x1 - x0) * self._s)), max(1, round((y1 - y0) * self._s)))
        self._far = 4.0 * max(x1 - x0, y1 - y0)
        self.fps = fps
        self.human = human
        self._window: Any = None
        self._clock: Any = None
        self._canvas = pygame.Surface(self.size)
        self._shadow = pygame.Surface(self.size)
        self._shadow.set_colorkey(BACKGROUND)
        self._shadow.set_alpha(170)
        self._edges = [(p, np.roll(p, -1, axis=0)) for p in tmap.obstacles]

    def _px(self, x: float, y: float) -> tuple[int, int]:
        return (round((x - self._x0) * self._s), round((self._y1 - y) * self._s))

    def draw(self, positions: np.ndarray, n_pursuers: int, radius: float, seen: np.ndarray,
             trail: list[np.ndarray], broke: list[np.ndarray | None],
             lines: np.ndarray) -> np.ndarray | None:
        """Draw one frame.

        Args:
            positions: (n + m, 2) every body, pursuers first.
            n_pursuers: n.
            radius: agent radius in m.
            seen: (n, m) bool, pursuer i sees evader k.
            trail: past position arrays, oldest first.
            broke: per evader, where it escaped (a cross is drawn there) or None.
            lines: (m,) bool, draw sight lines to evader k (in the episode when the step began).
        """
        pg = self._pg
        canvas = self._canvas
        canvas.fill(BACKGROUND)
        self._shadow.set_alpha(170 // max(n_pursuers, 1))  # darker where hidden from several
        for viewer in positions[:n_pursuers]:
            self._draw_shadow(viewer)
            canvas.blit(self._shadow, (0, 0))
        for poly in self.map.obstacles:
            pts = [self._px(x, y) for x, y in poly]
            pg.draw.polygon(canvas, OBSTACLE, pts)
        if self.map.bounds is not None:
            x0, y0, x1, y1 = self.map.bounds
            a, b = self._px(x0, y1), self._px(x1, y0)
            pg.draw.rect(canvas, WALL, pg.Rect(a[0], a[1], b[0] - a[0], b[1] - a[1]), 2)
        colours = [PURSUER] * n_pursuers + [EVADER] * (len(positions) - n_pursuers)
        if len(trail) > 1:
            hist = np.stack(trail)
            for i, colour in enumerate(colours):
                pts = [self._px(x, y) for x, y in hist[:, i]]
                faded = tuple(int(c + 0.55 * (255 - c)) for c in colour)
                pg.draw.lines(canvas, faded, False, pts, 2)
        for k in np.flatnonzero(lines):
            ev = self._px(*positions[n_pursuers + k])
            for i in range(n_pursuers):
                pg.draw.line(canvas, SEEN if seen[i, k] else BROKEN, self._px(*positions[i]), ev, 2)
        r_px = max(5, round(radius * self._s))  # px: visible even when the disc is tiny
        for i, colour in enumerate(colours):
            pg.draw.circle(canvas, colour, self._px(*positions[i]), r_px)
        for at in broke:
            if at is not None:
                cx, cy = self._px(*at)
                d = r_px + 4
                pg.draw.line(canvas, BROKEN, (cx - d, cy - d), (cx + d, cy + d), 3)
                pg.draw.line(canvas, BROKEN, (cx - d, cy + d), (cx + d, cy - d), 3)
        if self.human:
            if self._window is None:
                pg.display.init()
                pg.display.set_caption("vistrack tracking_v0")
                self._window = pg.display.set_mode(self.size)
                self._clock = pg.time.Clock()
            self._window.blit(canvas, (0, 0))
            pg.event.pump()
            pg.display.flip()
            self._clock.tick(self.fps)
            return None
        return np.transpose(np.array(pg.surfarray.pixels3d(canvas)), (1, 0, 2)).copy()

    def _draw_shadow(self, v: np.ndarray) -> None:
        """Each edge casts the quad from the edge away from the viewer; their union is the shadow."""
        pg = self._pg
        self._shadow.fill(BACKGROUND)
        for p, q in self._edges:
            dp = p - v
            dq = q - v
            fp = p + dp * (self._far / np.maximum(np.hypot(dp[:, 0], dp[:, 1]), 1e-9))[:, None]
            fq = q + dq * (self._far / np.maximum(np.hypot(dq[:, 0], dq[:, 1]), 1e-9))[:, None]
            for k in range(len(p)):
                quad = [self._px(*p[k]), self._px(*q[k]), self._px(*fq[k]), self._px(*fp[k])]
                pg.draw.polygon(self._shadow, SHADOW, quad)

    def close(self) -> None:
        if self._window is not None:
            self._pg.display.quit()
            self._window = None
