"""Maps: the JSON map format, its validation, the built-in maps and `load_map`.

Frame and units as in `vistrack.envs.state` (metres, radians counter-clockwise from +x).

JSON format (one object)::

    {"name": "my_map",                          # str
     "bounds": [xmin, ymin, xmax, ymax],         # bounding walls, or null for an open plane
     "obstacles": [[[x, y], [x, y], ...], ...],  # simple polygons, >= 3 vertices, either orientation
     "spawn": {"pursuer": [xmin, ymin, xmax, ymax], "evader": [...]}}   # optional spawn boxes

Validation (shapely): finite numbers, >= 3 distinct vertices, a simple polygon of non-zero area,
obstacles pairwise disjoint (touching counts as overlapping: merge such pieces into one polygon),
spawn boxes inside the bounds. Polygons are stored counter-clockwise whatever the input order; a
closing vertex equal to the first one is dropped. A bad file raises a ValueError naming the file,
the obstacle index and the problem; nothing is cached, so nothing half-built survives an error.

Built-in maps (`load_map(name, **params)`):

* ``corner`` (``wedge_angle`` in (0, pi), default pi/2): exactly the corner solver's frame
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
"""

from __future__ import annotations

import inspect
import json
import math
import os
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import shapely
from shapely.geometry import LinearRing, Polygon, box

from vistrack.envs.state import TrackingMap

MapSpec = str | os.PathLike | TrackingMap
ROLES = ("pursuer", "evader")


# ---------------------------------------------------------------- polygon helpers

def signed_area(poly: np.ndarray) -> float:
    """Shoelace area of an (n, 2) polygon: positive when counter-clockwise."""
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def convex_vertex_mask(poly: np.ndarray) -> np.ndarray:
    """(n,) bool: which vertices of a CCW polygon are convex (interior angle < pi)."""
    prev = poly - np.roll(poly, 1, axis=0)
    nxt = np.roll(poly, -1, axis=0) - poly
    return (prev[:, 0] * nxt[:, 1] - prev[:, 1] * nxt[:, 0]) > 0.0


def is_convex(poly: np.ndarray) -> bool:
    """Whether a CCW polygon has no reflex vertex (collinear vertices allowed)."""
    prev = poly - np.roll(poly, 1, axis=0)
    nxt = np.roll(poly, -1, axis=0) - poly
    return bool(np.all(prev[:, 0] * nxt[:, 1] - prev[:, 1] * nxt[:, 0] >= 0.0))


def convex_pieces(poly: np.ndarray) -> list[np.ndarray]:
    """Split a simple CCW polygon into convex CCW pieces whose union is the polygon.

    Convex polygons come back whole; concave ones are triangulated (constrained Delaunay, no
    new vertices) and neighbouring triangles are merged while the union stays convex.
    """
    if is_convex(poly):
        return [poly]
    tris = shapely.constrained_delaunay_triangles(Polygon(poly))
    index = {(float(x), float(y)): i for i, (x, y) in enumerate(poly)}
    pieces: list[list[int]] = []
    for tri in tris.geoms:
        idx = [index[(float(x), float(y))] for x, y in tri.exterior.coords[:-1]]
        if signed_area(poly[idx]) < 0:
            idx.reverse()
        pieces.append(idx)
    merged = True
    while merged:
        merged = False
        for i in range(len(pieces)):
            for j in range(i + 1, len(pieces)):
                joined = _join(pieces[i], pieces[j])
                if joined is not None and is_convex(poly[joined]):
                    pieces[i] = joined
                    del pieces[j]
                    merged = True
                    break
            if merged:
                break
    return [poly[idx] for idx in pieces]


def _join(a: list[int], b: list[int]) -> list[int] | None:
    """The cycle of two CCW index cycles sharing an edge (u->v in a, v->u in b), or None."""
    edges_b = {(b[k], b[(k + 1) % len(b)]): k for k in range(len(b))}
    for k in range(len(a)):
        u, v = a[k], a[(k + 1) % len(a)]
        if (v, u) in edges_b:
            a_rot = a[k + 1:] + a[:k + 1]           # v ... u
            m = edges_b[(v, u)]
            b_rot = b[m + 1:] + b[:m + 1]           # u ... v
            return a_rot + b_rot[1:-1]
    return None


# ---------------------------------------------------------------- validation

def _box(value: Any, what: str, source: str) -> tuple[float, float, float, float]:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{source}: {what} must be [xmin, ymin, xmax, ymax], got {value!r}") from None
    if arr.shape != (4,) or not np.all(np.isfinite(arr)) or arr[0] >= arr[2] or arr[1] >= arr[3]:
        raise ValueError(f"{source}: {what} must be 4 finite numbers [xmin, ymin, xmax, ymax] "
                         f"with xmin < xmax and ymin < ymax, got {value!r}")
    return (float(arr[0]), float(arr[1]), float(arr[2]), float(arr[3]))


def _polygon(value: Any, i: int, source: str) -> np.ndarray:
    where = f"{source}: obstacle {i}"
    try:
        poly = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{where}: must be a list of [x, y] pairs") from None
    if poly.ndim != 2 or poly.shape[1] != 2:
        raise ValueError(f"{where}: must be a list of [x, y] pairs, got shape {poly.shape}")
    if not np.all(np.isfinite(poly)):
        raise ValueError(f"{where}: coordinates must be finite numbers")
    if len(poly) >= 2 and np.array_equal(poly[0], poly[-1]):
        poly = poly[:-1]  # a closed ring repeats its first vertex
    if len(poly) < 3:
        raise ValueError(f"{where}: needs at least 3 vertices, got {len(poly)}")
    if np.any(np.all(poly == np.roll(poly, -1, axis=0), axis=1)):
        raise ValueError(f"{where}: repeated consecutive vertex")
    if not LinearRing(poly).is_simple:
        raise ValueError(f"{where}: not a simple polygon (its edges cross or touch)")
    area = signed_area(poly)
    if abs(area) <= 1e-12 * max(1.0, float(np.ptp(poly, axis=0).max()) ** 2):
        raise ValueError(f"{where}: zero area")
    if not Polygon(poly).is_valid:
        raise ValueError(f"{where}: invalid polygon ({shapely.is_valid_reason(Polygon(poly))})")
    return np.ascontiguousarray(poly if area > 0 else poly[::-1])


def validate_map(name: str, obstacles: Sequence[Any], bounds: Any = None,
                 spawn: Mapping[str, Any] | None = None, params: Mapping[str, Any] | None = None,
                 source: str = "map") -> TrackingMap:
    """Check every part of a map and build the `TrackingMap` (see the module docstring).

    Raises:
        ValueError: naming `source`, the obstacle index and the problem.
    """
    if not isinstance(name, str) or not name:
        raise ValueError(f"{source}: name must be a non-empty string, got {name!r}")
    if isinstance(obstacles, np.ndarray | str) or not isinstance(obstacles, Sequence):
        raise ValueError(f"{source}: obstacles must be a list of polygons")
    polys = [_polygon(p, i, source) for i, p in enumerate(obstacles)]
    shapes = [Polygon(p) for p in polys]
    pairs = shapely.STRtree(shapes).query(shapes, predicate="intersects") if shapes else [[], []]
    for i, j in zip(*pairs, strict=True):
        if i < j:
            raise ValueError(f"{source}: obstacles {i} and {j} overlap or touch "
                             "(merge them into one polygon or move them apart)")
    b = None if bounds is None else _box(bounds, "bounds", source)
    if b is not None:
        room = box(*b)
        for i, shape in enumerate(shapes):
            if not shape.intersects(room):
                raise ValueError(f"{source}: obstacle {i} lies entirely outside the bounds {b}")
    sp: dict[str, list[float]] | None = None
    if spawn is not None:
        if not isinstance(spawn, Mapping):
            raise ValueError(f"{source}: spawn must map 'pursuer'/'evader' to boxes, got {spawn!r}")
        sp = {}
        for role, value in spawn.items():
            if role not in ROLES:
                raise ValueError(f"{source}: spawn key {role!r} is not one of {ROLES}")
            s = _box(value, f"spawn[{role!r}]", source)
            if b is not None and not (b[0] <= s[0] and b[1] <= s[1] and s[2] <= b[2] and s[3] <= b[3]):
                raise ValueError(f"{source}: spawn[{role!r}] {s} is not inside the bounds {b}")
            sp[role] = list(s)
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


# ---------------------------------------------------------------- JSON

def map_from_dict(data: Any, source: str = "<dict>") -> TrackingMap:
    """A validated map from the JSON object layout of the module docstring."""
    if not isinstance(data, Mapping):
        raise ValueError(f"{source}: a map must be a JSON object, got {type(data).__name__}")
    unknown = set(data) - {"name", "bounds", "obstacles", "spawn", "params"}
    if unknown:
        raise ValueError(f"{source}: unknown map keys {sorted(unknown)}")
    for key in ("name", "obstacles"):
        if key not in data:
            raise ValueError(f"{source}: missing key {key!r}")
    return validate_map(data["name"], data["obstacles"], data.get("bounds"), data.get("spawn"),
                        data.get("params"), source)


def map_to_dict(tmap: TrackingMap) -> dict[str, Any]:
    """The JSON object of a map (inverse of `map_from_dict`)."""
    out: dict[str, Any] = {"name": tmap.name,
                           "bounds": None if tmap.bounds is None else list(tmap.bounds),
                           "obstacles": [p.tolist() for p in tmap.obstacles]}
    if tmap.spawn is not None:
        out["spawn"] = {k: list(v) for k, v in tmap.spawn.items()}
    if tmap.params:
        out["params"] = dict(tmap.params)
    return out


def load_map_file(path: str | os.PathLike) -> TrackingMap:
    """Read and validate a JSON map file (errors name the file)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise ValueError(f"map file {str(p)!r} cannot be read: {exc.strerror or exc}") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"map file {str(p)!r}: invalid JSON: {exc}") from None
    return map_from_dict(data, source=f"map file {str(p)!r}")


def save_map(tmap: TrackingMap, path: str | os.PathLike) -> None:
    """Write a map as JSON (loadable with `load_map(path)`)."""
    Path(path).write_text(json.dumps(map_to_dict(tmap), indent=1), encoding="utf-8")


# ---------------------------------------------------------------- built-ins

CORNER_HALF = 10.0  # m: the corner map's bounds are [-10, 10]^2
_CORNER_CUT = 12.0  # m: the wedge is cut by [-12, 12]^2, beyond the bounds


def corner_map(wedge_angle: float = math.pi / 2) -> TrackingMap:
    """One convex wedge in the corner solver's frame (see the module docstring)."""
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


BUILTIN_MAPS: dict[str, Callable[..., TrackingMap]] = {
    "corner": corner_map, "pillars": pillars_map, "office": office_map, "random": random_map,
}


def builtin_names() -> list[str]:
    return sorted(BUILTIN_MAPS)


def load_map(spec: MapSpec, **params: Any) -> TrackingMap:
    """A map from a built-in name (with its params), a JSON file path, or a `TrackingMap`.

    Raises:
        ValueError: unknown name, params a map does not take, or a bad file.
    """
    if isinstance(spec, TrackingMap):
        if params:
            raise ValueError(f"map params {sorted(params)} cannot apply to a ready TrackingMap")
        return validate_map(spec.name, spec.obstacles, spec.bounds, spec.spawn, spec.params,
                            source=f"map {spec.name!r}")
    if isinstance(spec, str) and spec in BUILTIN_MAPS:
        builder = BUILTIN_MAPS[spec]
        valid = list(inspect.signature(builder).parameters)
        unknown = sorted(set(params) - set(valid))
        if unknown:
            raise ValueError(f"map {spec!r} takes params {valid}, got unknown {unknown}")
        return builder(**params)
    if isinstance(spec, str | os.PathLike):
        path = Path(spec)
        if path.suffix == ".json" or path.exists():
            if params:
                raise ValueError(f"map params {sorted(params)} cannot apply to map file {str(path)!r}")
            return load_map_file(path)
        raise ValueError(f"unknown map {str(spec)!r}: use one of {builtin_names()} "
                         "or a path to a .json map file")
    raise ValueError(f"map must be a built-in name, a .json path or a TrackingMap, got {type(spec).__name__}")
