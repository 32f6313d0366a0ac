"""Whether a map is the corner game, decided from its geometry: `find_wedge`.

The corner game (paper §III, `vistrack.policies.corner`) is played around one convex corner
whose two edges run on for ever. A map is that game when, inside its bounds, it is exactly
such a wedge: it has bounds, exactly one obstacle, and that obstacle's part inside the bounds
is the cone of one convex vertex (its apex, strictly inside the bounds) between its two edges,
both running to the bounds. Then the walls are the only difference from the paper's plane (as
on the built-in ``corner`` map, whose wedge is cut beyond its bounds).

The apex, the edges and the angle are read off the polygon and the cone is verified: the
obstacle inside the bounds and the cone inside the bounds differ nowhere by more than
`TOLERANCE` times the size of the bounds. A map's ``params`` never make a map a corner map
(a file can carry any params); where the geometry agrees with ``params["wedge_angle"]`` to
1e-9 rad, that value is taken as the exact angle, and edge1 as edge0 turned by exactly it
(vertices are rounded numbers; on the built-in map the corner is then exactly
``Corner((0, 0), (1, 0), (cos theta, -sin theta))``).

Frame: world coordinates (m). `Wedge.edge0` is the unit direction of the edge that the solver
maps to polar angle 0, `Wedge.edge1` the one it maps to -angle (`vistrack.policies.corner.Corner`
takes them as they are); on the built-in map the apex is the origin and edge0 is +x.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass

import numpy as np
from shapely.geometry import Point, Polygon, box
from shapely.geometry.polygon import orient

from vistrack.envs.state import TrackingMap

TOLERANCE = 1e-6
"""Largest deviation from an exact wedge, relative to the size of the bounds."""

_ANGLE_MATCH = 1e-9  # rad: params["wedge_angle"] taken as the exact angle within this


@dataclass(frozen=True)
class Wedge:
    """The corner of a corner-game map (see the module docstring).

    Attributes:
        vertex: (x, y) of the apex in m.
        edge0: unit direction of the edge at polar angle 0 of the solver's frame.
        edge1: unit direction of the edge at polar angle -angle.
        angle: the obstacle's angle theta_o at the apex in rad, in (0, pi).
    """

    vertex: tuple[float, float]
    edge0: tuple[float, float]
    edge1: tuple[float, float]
    angle: float

    def in_solver_frame(self) -> bool:
        """Whether world coordinates are the solver's (apex at the origin, edge0 along +x)."""
        return self.vertex == (0.0, 0.0) and self.edge0 == (1.0, 0.0)


_FOUND: weakref.WeakKeyDictionary[TrackingMap, Wedge | None] = weakref.WeakKeyDictionary()


def find_wedge(tmap: TrackingMap) -> Wedge | None:
    """The map's wedge if the map is the corner game (module docstring), else None (cached per map)."""
    if tmap not in _FOUND:
        _FOUND[tmap] = _find(tmap)
    return _FOUND[tmap]


def _find(tmap: TrackingMap) -> Wedge | None:
    if tmap.bounds is None or len(tmap.obstacles) != 1:
        return None
    room = box(*tmap.bounds)
    scale = max(tmap.bounds[2] - tmap.bounds[0], tmap.bounds[3] - tmap.bounds[1])
    tol = TOLERANCE * scale
    inside = Polygon(tmap.obstacles[0]).intersection(room)
    if inside.is_empty or inside.geom_type != "Polygon":
        return None
    ring = _corners(np.asarray(orient(inside, 1.0).exterior.coords)[:-1], tol)
    on_wall = np.array([room.exterior.distance(_point(p)) <= tol for p in ring])
    apex = np.flatnonzero(~on_wall)
    if len(ring) < 3 or len(apex) != 1:
        return None
    i = int(apex[0])
    v = ring[i]
    if room.exterior.distance(_point(v)) <= tol:
        return None
    e0 = _unit(ring[i - 1] - v)  # counter-clockwise ring: the previous vertex lies along edge0
    e1 = _unit(ring[(i + 1) % len(ring)] - v)
    angle = math.atan2(e1[0] * e0[1] - e1[1] * e0[0], float(e1 @ e0))
    if not 0.0 < angle < math.pi or math.sin(angle) < 1e-6:
        return None
    reach = 4.0 * (scale + float(np.hypot(*(v - np.asarray(room.centroid.coords[0]))))) / math.sin(angle)
    cone = Polygon([v, v + reach * e0, v + reach * (e0 + e1), v + reach * e1]).intersection(room)
    if not inside.symmetric_difference(cone).buffer(-tol).is_empty:
        return None
    given = tmap.params.get("wedge_angle")
    if isinstance(given, int | float) and not isinstance(given, bool) and abs(float(given) - angle) <= _ANGLE_MATCH:
        angle = float(given)  # the exact angle, and edge1 exactly edge0 turned by -angle
        c, s = math.cos(angle), math.sin(angle)
        e1 = np.array([c * e0[0] + s * e0[1], -s * e0[0] + c * e0[1]])
    return Wedge((float(v[0]), float(v[1])), (float(e0[0]), float(e0[1])), (float(e1[0]), float(e1[1])), angle)


def _corners(ring: np.ndarray, tol: float) -> np.ndarray:
    """The ring without repeated vertices and without vertices on the line of their neighbours."""
    keep = list(ring)
    changed = True
    while changed and len(keep) > 3:
        changed = False
        for k in range(len(keep)):
            a, b, c = keep[k - 1], keep[k], keep[(k + 1) % len(keep)]
            ab, ac = b - a, c - a
            span = float(np.hypot(*ac))
            if span == 0.0 or abs(ab[0] * ac[1] - ab[1] * ac[0]) / span <= tol:
                del keep[k]
                changed = True
                break
    return np.array(keep)


def _unit(d: np.ndarray) -> np.ndarray:
    n = float(np.hypot(*d))
    return d / n if n > 0 else d


def _point(p: np.ndarray) -> Point:
    return Point(float(p[0]), float(p[1]))
