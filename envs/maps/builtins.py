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
* ``random`` (``map_seed``: int, default 0; ``n_obstacles``: default 6; ``size``: room side in m):
  seeded random star-shaped (possibly concave) polygons, 3-8 vertices each, at least 0.8 m apart, in
  a square room of side 20 m up to 20 obstacles, growing as 20 sqrt(n / 20) m beyond (the same
  density: 500 obstacles, 3,111 vertices for seed 0, in 100 m). Every map is validated like a JSON
  one (simple, pairwise disjoint polygons, checked with shapely); a count that does not fit raises.

A new built-in map is one function here returning `validate_map(...)` (its keyword arguments
are its map parameters, with defaults) and one line in `vistrack.envs.maps.catalog.BUILTIN_MAPS`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from shapely.geometry import Polygon, box

from vistrack.envs.maps.validation import validate_map
from vistrack.envs.params import MAX_MAGNITUDE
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



RANDOM_ROOM = 20.0  # m: the random map's room side up to RANDOM_DENSE obstacles
RANDOM_DENSE = 20  # obstacles that fit a 20 m room at the generator's spacing; beyond, the room grows
RANDOM_GAP = 0.8  # m: least distance between two random obstacles
_RANDOM_REACH = 2.5  # m: largest distance from an obstacle's centre to its vertices


def random_room(n_obstacles: int) -> float:
    """Side in m of the random map's square room: 20 m up to 20 obstacles, then growing with
    sqrt(n) so that the density (one obstacle per 20 m^2) stays that of 20 in 20 m."""
    return RANDOM_ROOM * max(1.0, math.sqrt(n_obstacles / RANDOM_DENSE))


MAX_RANDOM_OBSTACLES = 10_000
"""The most obstacles `random_map` draws: 10,000 take ~30 s on one core (rejection sampling), more
would look like a hang; the big-map benchmarks use 320-500."""


def random_map(map_seed: int = 0, n_obstacles: int = 6, size: float | None = None) -> TrackingMap:
    """Seeded random star-shaped polygons (3-8 vertices, possibly concave) in a square room.

    Args:
        map_seed: generator seed (non-negative int).
        n_obstacles: how many obstacles (non-negative int); each is at most 2.5 m from its
            centre and at least 0.8 m from every other.
        size: room side in m (default `random_room(n_obstacles)`: 20 m up to 20 obstacles).

    Raises:
        ValueError: bad arguments, or `n_obstacles` that do not fit the room (naming both).
    """
    if isinstance(map_seed, bool) or not isinstance(map_seed, int | np.integer) or map_seed < 0:
        raise ValueError(f"map_seed must be a non-negative int, got {map_seed!r}")
    if isinstance(n_obstacles, bool) or not isinstance(n_obstacles, int | np.integer) or n_obstacles < 0:
        raise ValueError(f"n_obstacles must be a non-negative int, got {n_obstacles!r}")
    if n_obstacles > MAX_RANDOM_OBSTACLES:
        raise ValueError(f"n_obstacles must be <= {MAX_RANDOM_OBSTACLES:,} (about 62,000 vertices, ~30 s to "
                         f"draw), got {n_obstacles:,}")
    side = random_room(int(n_obstacles)) if size is None else size
    if isinstance(side, bool) or not isinstance(side, int | float | np.floating) or not (
            math.isfinite(side) and 8.0 <= side <= MAX_MAGNITUDE):
        raise ValueError(f"size must be a room side in m in [8, {MAX_MAGNITUDE:g}], got {size!r}")
    side = float(side)
    polys = _random_polygons(np.random.default_rng(int(map_seed)), int(n_obstacles), side)
    if len(polys) < n_obstacles:
        raise ValueError(f"random map (map_seed={int(map_seed)}): only {len(polys)} of {int(n_obstacles)} "
                         f"obstacles fit a {side:g} m room; give a larger size")
    params: dict[str, Any] = {"map_seed": int(map_seed), "n_obstacles": int(n_obstacles)}
    if size is not None:
        params["size"] = side
    return validate_map(f"random-{int(map_seed)}", [p.tolist() for p in polys], (0.0, 0.0, side, side),
                        params=params, source="random map")


def _random_polygons(rng: np.random.Generator, n_obstacles: int, side: float) -> list[np.ndarray]:
    """Rejection sampling of the random map's obstacles. Placed ones are bucketed by centre in
    cells wider than two reaches plus the gap, so a candidate is compared with those of the 3 x 3
    cells around it only: every obstacle closer than the gap is among them, so the draws and the
    map are those of comparing it with every placed obstacle (as this generator first did)."""
    room = box(1.0, 1.0, side - 1.0, side - 1.0)
    cell = 2 * _RANDOM_REACH + RANDOM_GAP + 0.2
    buckets: dict[tuple[int, int], list[Polygon]] = {}
    polys: list[np.ndarray] = []
    for _ in range(200 * max(1, n_obstacles)):
        if len(polys) == n_obstacles:
            break
        n = int(rng.integers(3, 9))
        centre = rng.uniform(2.5, side - 2.5, size=2)
        ang = np.sort(rng.uniform(0.0, 2 * np.pi, size=n))
        if np.max(np.diff(np.r_[ang, ang[0] + 2 * np.pi])) > 0.9 * np.pi:
            continue  # keep the star shape around its centre
        rad = rng.uniform(0.8, _RANDOM_REACH) * rng.uniform(0.55, 1.0, size=n)
        poly = (centre + np.stack([rad * np.cos(ang), rad * np.sin(ang)], axis=1)).round(4)
        shape = Polygon(poly)
        if not shape.is_valid or not room.contains(shape):
            continue
        cx, cy = int(centre[0] // cell), int(centre[1] // cell)
        near = [o for i in (-1, 0, 1) for j in (-1, 0, 1) for o in buckets.get((cx + i, cy + j), ())]
        if any(shape.distance(o) < RANDOM_GAP for o in near):
            continue
        polys.append(poly)
        buckets.setdefault((cx, cy), []).append(shape)
    return polys
