"""The built-in maps, each a function of its map parameters (``map_params``).

* ``corner`` (``wedge_angle`` in (0, pi), default pi/2, or ``wedge_deg`` in degrees): exactly the corner solver's frame
  (`vistrack.policies.corner`): one convex obstacle with its vertex at the origin and its edges
  along polar angles 0 and -wedge_angle, i.e. vertex 0 of the polygon is (0, 0), the edge to the
  previous (last) vertex runs along +x and the edge to the next vertex along angle -wedge_angle.
  Bounds are the 20 m x 20 m box [-10, 10]^2; the wedge is cut by the box [-12, 12]^2, so inside
  the bounds it acts as the semi-infinite wedge of the paper.
* ``pillars``: a 20 m x 20 m room with five convex obstacles (19 vertices), in the spirit of the
  paper's general-environment figures (§IV).
* ``office``: a 20 m x 14 m floor with concave walls (an L, a T and a C-shaped room) and a desk.
* ``random`` (``map_seed``: int, default 0; ``n_obstacles``: default 6): seeded random star-shaped
  (possibly concave) polygons in a 20 m x 20 m room, at least 0.8 m apart.

A new built-in map is one function here returning `validate_map(...)` (its keyword arguments
are its map parameters, with defaults) and one line in `vistrack.envs.maps.catalog.BUILTIN_MAPS`.
"""

from __future__ import annotations

import math

import numpy as np
from shapely.geometry import Polygon, box

from vistrack.envs.maps.validation import validate_map
from vistrack.envs.state import TrackingMap

CORNER_HALF = 10.0  # m: the corner map's bounds are [-10, 10]^2
_CORNER_CUT = 12.0  # m: the wedge is cut by [-12, 12]^2, beyond the bounds


CORNER_WEDGE_DEG = 90.0
"""The corner map's default obstacle angle in degrees (a right angle, as in the paper's figures)."""
_CORNER_WEDGE = math.radians(CORNER_WEDGE_DEG)  # rad: pi / 2


def corner_map(wedge_angle: float = _CORNER_WEDGE, wedge_deg: float | None = None) -> TrackingMap:
    """One convex wedge in the corner solver's frame (see the module docstring); `wedge_deg`
    gives the angle in degrees instead (the map's params hold it in rad either way)."""
    if wedge_deg is not None:
        if wedge_angle != _CORNER_WEDGE:
            raise ValueError("give wedge_deg or wedge_angle, not both")
        if isinstance(wedge_deg, bool) or not isinstance(wedge_deg, int | float) or not 0 < wedge_deg < 180:
            raise ValueError(f"wedge_deg must be a number of degrees in (0, 180), got {wedge_deg!r}")
        wedge_angle = math.radians(wedge_deg)
    theta = float(wedge_angle)
    if not (math.isfinite(theta) and 0.0 < theta < math.pi):
        raise ValueError(f"wedge_angle must be in (0, pi) rad, got {wedge_angle!r}")
    c, s = math.cos(theta), math.sin(theta)
    reach = _CORNER_CUT / max(abs(c), s)
    verts = [(0.0, 0.0), (reach * c, -reach * s)]
    if theta > 3 * math.pi / 4:
        verts.append((-_CORNER_CUT, -_CORNER_CUT))
    if theta > math.pi / 4:
        verts.append((_CORNER_CUT, -_CORNER_CUT))
    verts.append((_CORNER_CUT, 0.0))
    h = CORNER_HALF
    return validate_map("corner", [verts], (-h, -h, h, h), params={"wedge_angle": theta},
                        source="corner map")



def pillars_map() -> TrackingMap:
    """Five convex obstacles (19 vertices) in a 20 m x 20 m room."""
    ang = np.pi / 2 + 2 * np.pi * np.arange(5) / 5
    pentagon = np.stack([8.0 + 1.8 * np.cos(ang), 8.0 + 1.8 * np.sin(ang)], axis=1).round(6)
    obstacles = [
        [(4.0, 13.0), (7.0, 12.0), (5.5, 16.0)],
        [(11.0, 14.0), (15.0, 14.0), (15.0, 16.5), (11.0, 16.5)],
        pentagon.tolist(),
        [(15.0, 5.5), (17.5, 8.0), (15.0, 10.5), (12.5, 8.0)],
        [(3.0, 3.0), (6.0, 3.5), (3.5, 5.5)],
    ]
    return validate_map("pillars", obstacles, (0.0, 0.0, 20.0, 20.0), source="pillars map")



def office_map() -> TrackingMap:
    """Concave walls (L, T, C-shaped room) and a desk on a 20 m x 14 m floor."""
    obstacles = [
        [(0.0, 6.8), (5.8, 6.8), (5.8, 3.0), (6.2, 3.0), (6.2, 7.2), (0.0, 7.2)],                # L
        [(9.8, 0.0), (10.2, 0.0), (10.2, 4.0), (12.0, 4.0), (12.0, 4.4), (8.0, 4.4), (8.0, 4.0),
         (9.8, 4.0)],                                                                           # T
        [(12.0, 8.0), (18.0, 8.0), (18.0, 13.0), (12.0, 13.0), (12.0, 12.6), (17.6, 12.6),
         (17.6, 8.4), (12.0, 8.4)],                                                             # C
        [(7.0, 9.0), (9.0, 9.0), (9.0, 10.5), (7.0, 10.5)],                                     # desk
    ]
    return validate_map("office", obstacles, (0.0, 0.0, 20.0, 14.0), source="office map")



def random_map(map_seed: int = 0, n_obstacles: int = 6) -> TrackingMap:
    """Seeded random star-shaped polygons (3-8 vertices, possibly concave) in a 20 m room."""
    if isinstance(map_seed, bool) or not isinstance(map_seed, int | np.integer) or map_seed < 0:
        raise ValueError(f"map_seed must be a non-negative int, got {map_seed!r}")
    if isinstance(n_obstacles, bool) or not isinstance(n_obstacles, int | np.integer) or n_obstacles < 0:
        raise ValueError(f"n_obstacles must be a non-negative int, got {n_obstacles!r}")
    rng = np.random.default_rng(int(map_seed))
    bounds = (0.0, 0.0, 20.0, 20.0)
    room = box(1.0, 1.0, 19.0, 19.0)
    polys: list[np.ndarray] = []
    shapes: list[Polygon] = []
    for _ in range(200 * max(1, n_obstacles)):
        if len(polys) == n_obstacles:
            break
        n = int(rng.integers(3, 9))
        centre = rng.uniform(2.5, 17.5, size=2)
        ang = np.sort(rng.uniform(0.0, 2 * np.pi, size=n))
        if np.max(np.diff(np.r_[ang, ang[0] + 2 * np.pi])) > 0.9 * np.pi:
            continue  # keep the star shape around its centre
        rad = rng.uniform(0.8, 2.5) * rng.uniform(0.55, 1.0, size=n)
        poly = (centre + np.stack([rad * np.cos(ang), rad * np.sin(ang)], axis=1)).round(4)
        shape = Polygon(poly)
        if not shape.is_valid or not room.contains(shape):
            continue
        if any(shape.distance(o) < 0.8 for o in shapes):
            continue
        polys.append(poly)
        shapes.append(shape)
    return validate_map(f"random-{int(map_seed)}", [p.tolist() for p in polys], bounds,
                        params={"map_seed": int(map_seed), "n_obstacles": int(n_obstacles)},
                        source="random map")
