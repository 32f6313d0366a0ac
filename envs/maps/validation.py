"""Map validation: every part of a map checked (shapely) before a `TrackingMap` is built.

Finite numbers, >= 3 distinct vertices, a simple polygon of non-zero area, obstacles pairwise
disjoint (touching counts as overlapping: merge such pieces into one polygon), spawn boxes
inside the bounds. Polygons are stored counter-clockwise whatever the input order; a closing
vertex equal to the first one is dropped. Errors are InputErrors naming the source (a file, a
built-in map), the obstacle index and the problem (`InputError`, a ValueError).

Whether a valid map can be played (free room for the agents, spawn boxes clear of obstacles, a
mutually visible start) depends on the agent radius, so it is checked where the radius is
known: `vistrack.envs.maps.playable`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import shapely
from shapely.geometry import LinearRing, Point, Polygon, box

from vistrack.envs.errors import InputError
from vistrack.envs.params import MAX_MAGNITUDE, out_of_domain
from vistrack.envs.polygons import signed_area
from vistrack.envs.state import TrackingMap

ROLES = ("pursuer", "evader")
"""Keys of a map's spawn boxes."""


def _box(value: Any, what: str, source: str) -> tuple[float, float, float, float]:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError, OverflowError):
        raise InputError(f"{source}: {what} must be [xmin, ymin, xmax, ymax], got {value!r}") from None
    if arr.shape != (4,) or not np.all(np.isfinite(arr)) or arr[0] >= arr[2] or arr[1] >= arr[3]:
        raise InputError(f"{source}: {what} must be 4 finite numbers [xmin, ymin, xmax, ymax] "
                         f"with xmin < xmax and ymin < ymax, got {value!r}")
    if out_of_domain(arr):
        raise InputError(f"{source}: {what} must be at most {MAX_MAGNITUDE:g} m in magnitude "
                         f"(vistrack.envs.params.MAX_MAGNITUDE), got {value!r}")
    return (float(arr[0]), float(arr[1]), float(arr[2]), float(arr[3]))



def _polygon(value: Any, i: int, source: str) -> np.ndarray:
    where = f"{source}: obstacle {i}"
    try:
        poly = np.array(value, dtype=np.float64)
    except (TypeError, ValueError, OverflowError):
        raise InputError(f"{where}: must be a list of [x, y] pairs") from None
    if poly.ndim != 2 or poly.shape[1] != 2:
        raise InputError(f"{where}: must be a list of [x, y] pairs, got shape {poly.shape}")
    if not np.all(np.isfinite(poly)):
        raise InputError(f"{where}: coordinates must be finite numbers")
    if out_of_domain(poly):
        raise InputError(f"{where}: coordinates must be at most {MAX_MAGNITUDE:g} m in magnitude "
                         f"(vistrack.envs.params.MAX_MAGNITUDE), got {float(np.abs(poly).max()):g}")
    if len(poly) >= 2 and np.array_equal(poly[0], poly[-1]):
        poly = poly[:-1]  # a closed ring repeats its first vertex
    if len(poly) < 3:
        raise InputError(f"{where}: needs at least 3 vertices, got {len(poly)}")
    if np.any(np.all(poly == np.roll(poly, -1, axis=0), axis=1)):
        raise InputError(f"{where}: repeated consecutive vertex")
    if not LinearRing(poly).is_simple:
        raise InputError(f"{where}: not a simple polygon (its edges cross or touch)")
    area = signed_area(poly)
    if abs(area) <= 1e-12 * max(1.0, float(np.ptp(poly, axis=0).max()) ** 2):
        raise InputError(f"{where}: zero area")
    if not Polygon(poly).is_valid:
        raise InputError(f"{where}: invalid polygon ({shapely.is_valid_reason(Polygon(poly))})")
    return np.ascontiguousarray(poly if area > 0 else poly[::-1])



def validate_map(name: str, obstacles: Sequence[Any], bounds: Any = None,
                 spawn: Mapping[str, Any] | None = None, params: Mapping[str, Any] | None = None,
                 source: str = "map") -> TrackingMap:
    """Check every part of a map and build the `TrackingMap` (see the module docstring).

    Raises:
        InputError: naming `source`, the obstacle index and the problem.
    """
    if not isinstance(name, str) or not name:
        raise InputError(f"{source}: name must be a non-empty string, got {name!r}")
    if isinstance(obstacles, np.ndarray | str) or not isinstance(obstacles, Sequence):
        raise InputError(f"{source}: obstacles must be a list of polygons")
    polys = [_polygon(p, i, source) for i, p in enumerate(obstacles)]
    shapes = [Polygon(p) for p in polys]
    pairs = shapely.STRtree(shapes).query(shapes, predicate="intersects") if shapes else [[], []]
    for i, j in zip(*pairs, strict=True):
        if i < j:
            raise InputError(f"{source}: obstacles {i} and {j} overlap or touch "
                             "(merge them into one polygon or move them apart)")
    b = None if bounds is None else _box(bounds, "bounds", source)
    if b is not None:
        room = box(*b)
        for i, shape in enumerate(shapes):
            if not shape.intersects(room):
                raise InputError(f"{source}: obstacle {i} lies entirely outside the bounds {b}")
    sp: dict[str, list[float]] | None = None
    if spawn is not None:
        if not isinstance(spawn, Mapping):
            raise InputError(f"{source}: spawn must map 'pursuer'/'evader' to boxes, got {spawn!r}")
        sp = {}
        for role, value in spawn.items():
            if role not in ROLES:
                raise InputError(f"{source}: spawn key {role!r} is not one of {ROLES}")
            s = _box(value, f"spawn[{role!r}]", source)
            if b is not None and not (b[0] <= s[0] and b[1] <= s[1] and s[2] <= b[2] and s[3] <= b[3]):
                raise InputError(f"{source}: spawn[{role!r}] {s} is not inside the bounds {b}")
            sp[role] = list(s)
    if params is not None and not (isinstance(params, Mapping) and all(isinstance(k, str) for k in params)):
        raise InputError(f"{source}: params must map names to values, got {params!r}")
    return TrackingMap(name=name, obstacles=tuple(polys), bounds=b, spawn=sp, params=dict(params or {}))



def view_box(tmap: TrackingMap) -> tuple[float, float, float, float]:
    """The region the env samples, normalises and draws: the bounds, else a box around everything."""
    if tmap.bounds is not None:
        return tmap.bounds
    pts = [p for p in tmap.obstacles]
    pts += [np.array(s, dtype=np.float64).reshape(2, 2) for s in (tmap.spawn or {}).values()]
    if not pts:
        return (-10.0, -10.0, 10.0, 10.0)
    allp = np.concatenate(pts)
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    pad = max(2.0, 0.25 * float((hi - lo).max()))
    return (float(lo[0] - pad), float(lo[1] - pad), float(hi[0] + pad), float(hi[1] + pad))


def point_problem(tmap: TrackingMap, xy: Sequence[float]) -> str | None:
    """Why a point cannot hold an agent of `tmap` (outside its region, inside an obstacle, not a
    finite pair in the arithmetic's domain), or None. For user-given positions (figures' flags)."""
    p = np.asarray(xy, dtype=np.float64)
    if p.shape != (2,) or out_of_domain(p):
        return f"must be a finite (x, y) pair at most {MAX_MAGNITUDE:g} m in magnitude, got {tuple(p.ravel().tolist())}"
    x0, y0, x1, y1 = view_box(tmap)
    if not (x0 <= p[0] <= x1 and y0 <= p[1] <= y1):
        return f"{tuple(p.tolist())} is outside the map {tmap.name!r} ([{x0:g}, {x1:g}] x [{y0:g}, {y1:g}])"
    for i, poly in enumerate(tmap.obstacles):
        if Polygon(poly).covers(Point(p)):
            return f"{tuple(p.tolist())} is inside obstacle {i} of the map {tmap.name!r}"
    return None
