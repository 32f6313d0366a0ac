"""Reference for the tests: the world as it was before contact moved to `vistrack.envs.contact`,
every contact decided by pymunk's `segment_query_first` / `point_query` (kept verbatim, imports
aside). Correct only on pymunk >= 7.4 (7.3's index drops shapes near a sweep): the tests use it
on 7.4 as an independent implementation (Chipmunk's C code) of the same motion.

Original docstring: the physical world: a pymunk space of static obstacles and walls, and holonomic disc agents.

Frame and units as in `vistrack.envs.state`. Agents are discs of radius `radius` whose centres
move with the commanded velocity for one control period `dt`; they pass through each other
(the paper's players are points) but never overlap an obstacle or leave the bounds.

Why not `space.step`: a dynamic body driven through `body.velocity` sinks into walls by
pymunk's collision slop, and kinematic bodies ignore static shapes. The move is instead a
swept-circle "collide and slide" on pymunk queries: sweep the disc along the displacement
(`segment_query_first` with the agent radius, plus a small skin), stop just before the first
contact, drop the displacement's component into the contact normal and sweep the rest, at most
`MAX_SLIDES` times. Every accepted position is checked with a point query (clearance >= radius)
and the bounds; a position that fails is never taken, so the invariant holds whatever the speed,
wall thickness or corner sharpness.

Reproducibility: the pymunk space holds only static shapes and is only queried, never stepped,
so no episode state lives in it (pymunk copies of a stepped space do not replay exactly; nothing
here depends on that). Agent state is plain float64 arrays. The space is built from the map once
per env and rebuilt after unpickling.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pymunk

from vistrack.envs.maps import view_box
from vistrack.envs.state import TrackingMap

OBSTACLE = 0b01  # pymunk collision categories
WALL = 0b10
MAX_SLIDES = 4  # sweeps per move: enough to settle into a corner between two faces
_FILTER = pymunk.ShapeFilter(mask=OBSTACLE | WALL)


class World:
    """Static geometry plus agent positions and velocities (float64 arrays, one row per agent).

    Args:
        tmap: the map.
        radius: agent radius in m.
        max_speeds: (A,) speed bound of each agent in m/s.
        dt: control period in s.
    """

    def __init__(self, tmap: TrackingMap, radius: float, max_speeds: np.ndarray, dt: float) -> None:
        self.map = tmap
        self.radius = float(radius)
        self.max_speeds = np.asarray(max_speeds, dtype=np.float64)
        self.dt = float(dt)
        n = len(self.max_speeds)
        self.positions = np.zeros((n, 2))
        self.velocities = np.zeros((n, 2))
        xmin, ymin, xmax, ymax = view_box(tmap)
        self.box = (xmin, ymin, xmax, ymax)
        self.scale = max(xmax - xmin, ymax - ymin)
        self.skin = 1e-7 * max(1.0, self.scale)  # m: gap kept at contact, far above float error
        r = self.radius
        self._free = (xmin + r, ymin + r, xmax - r, ymax - r) if tmap.bounds is not None else None
        self._space: pymunk.Space | None = None
        self._build()

    def _build(self) -> None:
        space = pymunk.Space()
        static = space.static_body
        for pieces in self.map.pieces:
            for piece in pieces:
                shape = pymunk.Poly(static, [tuple(v) for v in piece])
                shape.filter = pymunk.ShapeFilter(categories=OBSTACLE)
                space.add(shape)
        if self.map.bounds is not None:
            x0, y0, x1, y1 = self.map.bounds
            for a, b in (((x0, y0), (x1, y0)), ((x1, y0), (x1, y1)), ((x1, y1), (x0, y1)),
                         ((x0, y1), (x0, y0))):
                seg = pymunk.Segment(static, a, b, 0.0)
                seg.filter = pymunk.ShapeFilter(categories=WALL)
                space.add(seg)
        self._space = space

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_space"] = None
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._build()

    # ------------------------------------------------------------ queries

    def clearance(self, point: np.ndarray) -> float:
        """Distance from `point` to the nearest obstacle or wall (negative inside an obstacle)."""
        assert self._space is not None
        hit = self._space.point_query_nearest((float(point[0]), float(point[1])), np.inf, _FILTER)
        d = np.inf if hit is None else float(hit.distance)
        if self.map.bounds is not None:
            x0, y0, x1, y1 = self.map.bounds
            x, y = float(point[0]), float(point[1])
            d = min(d, x - x0, x1 - x, y - y0, y1 - y)
        return d

    def is_free(self, x: float, y: float) -> bool:
        """Whether a disc of the agent radius at (x, y) overlaps nothing (touching allowed)."""
        free = self._free
        if free is not None and not (free[0] <= x <= free[2] and free[1] <= y <= free[3]):
            return False
        assert self._space is not None
        for info in self._space.point_query((x, y), self.radius, _FILTER):
            if info.distance < self.radius:
                return False
        return True

    # ------------------------------------------------------------ motion

    def move(self, velocity: Any) -> None:
        """Advance every agent by one period with commanded velocities (A, 2) in m/s."""
        dt = self.dt
        pos, vel = self.positions, self.velocities
        for i, (vx, vy) in enumerate(velocity):
            x0, y0 = float(pos[i, 0]), float(pos[i, 1])
            x, y = self._slide(x0, y0, float(vx) * dt, float(vy) * dt)
            pos[i] = (x, y)
            vel[i] = ((x - x0) / dt, (y - y0) / dt)

    def _slide(self, x: float, y: float, dx: float, dy: float) -> tuple[float, float]:
        space = self._space
        assert space is not None
        sweep = self.radius + self.skin
        for _ in range(MAX_SLIDES):
            length = (dx * dx + dy * dy) ** 0.5
            if length <= 1e-12:
                break
            hit = space.segment_query_first((x, y), (x + dx, y + dy), sweep, _FILTER)
            if hit is None:
                if self.is_free(x + dx, y + dy):
                    return x + dx, y + dy
                # the sweep started inside the skin of a face (roundoff) and missed it: slide
                # along the nearest surface instead of stepping into it
                near = space.point_query_nearest((x, y), sweep + self.skin, _FILTER)
                nx, ny = self._away(x, y, near)
            else:
                alpha = float(hit.alpha)
                travel = max(alpha * length - self.skin, 0.0) / length
                cx, cy = x + dx * travel, y + dy * travel
                if self.is_free(cx, cy):
                    x, y = cx, cy
                nx, ny = float(hit.normal.x), float(hit.normal.y)
                dx, dy = dx * (1.0 - alpha), dy * (1.0 - alpha)
            into = dx * nx + dy * ny
            if into < 0.0:  # remove the part of the displacement that points into the surface
                dx, dy = dx - into * nx, dy - into * ny
            elif hit is None:
                break
        return x, y

    def _away(self, x: float, y: float, near: pymunk.PointQueryInfo | None) -> tuple[float, float]:
        """Unit normal pointing from the nearest surface (obstacle, or a bound) to (x, y)."""
        best, normal = np.inf, (0.0, 0.0)
        if near is not None and near.shape is not None:
            gx, gy = float(near.gradient.x), float(near.gradient.y)
            best, normal = float(near.distance), (gx, gy)
        if self.map.bounds is not None:
            x0, y0, x1, y1 = self.map.bounds
            for dist, n in ((x - x0, (1.0, 0.0)), (x1 - x, (-1.0, 0.0)), (y - y0, (0.0, 1.0)),
                            (y1 - y, (0.0, -1.0))):
                if dist < best:
                    best, normal = dist, n
        return normal

    # ------------------------------------------------------------ placement

    def sample_free(self, rng: np.random.Generator, box: tuple[float, float, float, float] | None,
                    tries: int = 10_000) -> np.ndarray:
        """A uniformly random free position in `box` (default: the view box), by rejection."""
        x0, y0, x1, y1 = box if box is not None else self.box
        r = self.radius
        lo = np.array([x0 + r, y0 + r]) if box is None else np.array([x0, y0])
        hi = np.array([x1 - r, y1 - r]) if box is None else np.array([x1, y1])
        for _ in range(tries):
            p = rng.uniform(lo, hi)
            if self.is_free(float(p[0]), float(p[1])):
                return p
        raise RuntimeError(f"map {self.map.name!r}: no free position found in {box or self.box} "
                           f"after {tries} tries (radius {r} m)")
