"""The physical world: static obstacles and walls, and holonomic disc agents.

Frame and units as in `vistrack.envs.state`. Agents are discs of radius `radius` whose centres
move with the commanded velocity for one control period `dt`; they pass through each other
(the paper's players are points) but never overlap an obstacle or leave the bounds.

Motion is a swept-circle "collide and slide": sweep the disc along the displacement (radius
plus a small skin), stop just before the first contact, drop the displacement's component into
the contact normal and sweep the rest, at most `MAX_SLIDES` times. Every accepted position is
checked (clearance >= radius, inside the bounds); a position that fails is never taken, so the
invariant holds whatever the speed, wall thickness or corner sharpness. (A dynamic pymunk body
driven through its velocity would sink into walls by the collision slop.)

Contact is exact and independent of the pymunk release: pymunk is only the broad phase
(`Space.bb_query` for the shapes near a sweep), and every contact (time of impact, normal,
clearance) is decided by `vistrack.envs.contact`, which evaluates Chipmunk's own per-shape
definitions in plain float64. pymunk 7.3's `segment_query_first` missed shapes whose bounding
box the sweep's centre line does not enter; 7.4 fixed it; both now give the same moves, and on
7.4 they are the moves of the earlier versions of this module (see `vistrack.envs.contact` for
the one difference: ties between shapes go to the lowest index).

Reproducibility: the pymunk space holds only static shapes and is only queried, never stepped,
so no episode state lives in it. Agent state is plain float64 arrays. The space is built from
the map once per env and rebuilt after unpickling.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pymunk

from vistrack.envs import contact
from vistrack.envs.contact import ContactGeometry
from vistrack.envs.errors import InputError
from vistrack.envs.maps import view_box
from vistrack.envs.state import TrackingMap

OBSTACLE = 0b01  # pymunk collision categories
WALL = 0b10
MAX_SLIDES = 4  # sweeps per move: enough to settle into a corner between two faces
BROAD_PAD = 1e-6  # m per m of map size: broad-phase boxes grow by this beyond the query radius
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
        # a shape farther than a query's radius plus this from its box cannot be hit (the
        # narrow phase errs by ~1e-15 m): culling it changes nothing
        self.pad = BROAD_PAD * max(1.0, self.scale)
        r = self.radius
        self._free = (xmin + r, ymin + r, xmax - r, ymax - r) if tmap.bounds is not None else None
        self.geometry = ContactGeometry(tmap)
        self._arrays = self.geometry.lists()  # Python floats: faster interpreted queries
        self._space: pymunk.Space | None = None
        self._index: dict[pymunk.Shape, int] = {}
        self._build()

    def _build(self) -> None:
        """The broad phase: one pymunk shape per contact shape, mapped to its canonical index."""
        space = pymunk.Space()
        static = space.static_body
        geo = self.geometry
        self._index = {}
        for k in range(geo.n_shapes):
            if k < geo.n_polys:
                verts = geo.verts[geo.start[k]:geo.start[k + 1]]
                shape: pymunk.Shape = pymunk.Poly(static, [tuple(v) for v in verts])
                shape.filter = pymunk.ShapeFilter(categories=OBSTACLE)
            else:
                w = geo.walls[k - geo.n_polys]
                shape = pymunk.Segment(static, (w[0], w[1]), (w[2], w[3]), 0.0)
                shape.filter = pymunk.ShapeFilter(categories=WALL)
            space.add(shape)
            self._index[shape] = k
        self._space = space

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_space"] = None
        state["_index"] = {}
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._build()

    # ------------------------------------------------------------ queries

    def near_shapes(self, x0: float, y0: float, x1: float, y1: float, reach: float) -> list[int]:
        """Canonical indices, ascending, of the shapes whose box meets the box of the segment
        (x0, y0)-(x1, y1) grown by `reach` plus the broad-phase pad."""
        assert self._space is not None
        g = reach + self.pad
        bb = pymunk.BB(min(x0, x1) - g, min(y0, y1) - g, max(x0, x1) + g, max(y0, y1) + g)
        found = self._space.bb_query(bb, _FILTER)
        if not found:
            return []
        index = self._index
        return sorted(index[s] for s in found)

    def clearance(self, point: np.ndarray) -> float:
        """Distance from `point` to the nearest obstacle or wall (negative inside an obstacle)."""
        x, y = float(point[0]), float(point[1])
        d = math.inf
        for k in range(self.geometry.n_shapes):
            d = min(d, contact.point_query(*self._arrays, k, x, y)[0])
        if self.map.bounds is not None:
            x0, y0, x1, y1 = self.map.bounds
            d = min(d, x - x0, x1 - x, y - y0, y1 - y)
        return d

    def is_free(self, x: float, y: float, near: list[int] | None = None) -> bool:
        """Whether a disc of the agent radius at (x, y) overlaps nothing (touching allowed).
        `near`: candidate shapes covering the disc (default: asked of the broad phase)."""
        free = self._free
        if free is not None and not (free[0] <= x <= free[2] and free[1] <= y <= free[3]):
            return False
        r = self.radius
        for k in (self.near_shapes(x, y, x, y, r) if near is None else near):
            if contact.point_query(*self._arrays, k, x, y)[0] < r:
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

    def first_hit(self, x: float, y: float, dx: float, dy: float, r: float,
                  near: list[int] | None = None) -> tuple[float, float, float] | None:
        """(alpha, nx, ny) of the first contact of a disc of radius r swept by (dx, dy), or None.
        `near`: candidate shapes covering the sweep (default: asked of the broad phase)."""
        best: tuple[float, float, float] | None = None
        alpha = 1.0  # as Chipmunk: a contact counts only before the end of the sweep
        bx, by = x + dx, y + dy
        for k in (self.near_shapes(x, y, bx, by, r) if near is None else near):
            hit = contact.shape_segment_query(*self._arrays, k, x, y, bx, by, r)
            if hit[0] < alpha:
                alpha, best = hit[0], hit
        return best

    def _slide(self, x: float, y: float, dx: float, dy: float) -> tuple[float, float]:
        sweep = self.radius + self.skin
        for _ in range(MAX_SLIDES):
            length = math.sqrt(dx * dx + dy * dy)
            if length <= 1e-12:
                break
            # one broad-phase query covers every query of this sweep (extra candidates change
            # nothing): the sweep, both free checks and the nearest surface within sweep + skin
            near = self.near_shapes(x, y, x + dx, y + dy, sweep + self.skin)
            hit = self.first_hit(x, y, dx, dy, sweep, near)
            if hit is None:
                if self.is_free(x + dx, y + dy, near):
                    return x + dx, y + dy
                # the sweep started inside the skin of a face (roundoff) and missed it: slide
                # along the nearest surface instead of stepping into it
                nx, ny = self._away(x, y, sweep + self.skin, near)
            else:
                alpha, nx, ny = hit
                travel = max(alpha * length - self.skin, 0.0) / length
                cx, cy = x + dx * travel, y + dy * travel
                if self.is_free(cx, cy, near):
                    x, y = cx, cy
                dx, dy = dx * (1.0 - alpha), dy * (1.0 - alpha)
            into = dx * nx + dy * ny
            if into < 0.0:  # remove the part of the displacement that points into the surface
                dx, dy = dx - into * nx, dy - into * ny
            elif hit is None:
                break
        return x, y

    def _away(self, x: float, y: float, reach: float, near: list[int]) -> tuple[float, float]:
        """Unit normal pointing from the nearest surface within `reach` (a shape of `near`, else
        a bound) to (x, y); (0, 0) if there is none."""
        best, normal = reach, (0.0, 0.0)
        found = False
        for k in near:
            dist, _, _, gx, gy = contact.point_query(*self._arrays, k, x, y)
            if dist < best:  # as Chipmunk's nearest query: strictly closer, first in order
                best, normal, found = dist, (gx, gy), True
        if not found:
            best = math.inf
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
        raise InputError(f"map {self.map.name!r}: no free position found in {box or self.box} "
                         f"after {tries} tries (radius {r} m)")
