"""Exact line of sight among polygonal obstacles, and range scans.

Frame and units as in `vistrack.envs.state`. Definition: two points see each other when the
segment between them meets no obstacle's *interior*. Touching the boundary does not block:
a sight line that grazes a vertex or runs along an edge still sees (the paper's terminal
line through a corner is the last instant of visibility). A point inside an obstacle sees
nothing (a degenerate segment a == b "sees" iff a is not inside an obstacle).

Exactness: every decision is a sign of an orientation determinant. The vectorised float path
accepts a sign only when it exceeds Shewchuk's forward error bound; the rare segments with an
uncertain sign (grazing, collinear, endpoints on edges) are decided again in exact rational
arithmetic (floats are dyadic rationals: scaled to Python ints). A scalar query first asks a
pymunk space whether anything lies within a margin (1e-5 of the obstacles' extent) of the
segment (~2 us); only a near miss runs the vectorised test.

Use an `Occluders` built once per obstacle set (or pass a `TrackingMap`, which caches one);
passing a plain list of polygons rebuilds it on every call.

Spatial index (maps of `spatial.INDEX_MIN_ITEMS` edges or more, or as `spatial.index_mode` says):
the float test runs only on the edges of the grid cells along the segment and on the polygons
whose box holds its start (`grid_sight.blocked_grid`, compiled), and the exact fallback only on
the polygons whose box meets the segment's; the answers are those of the brute force over every
edge (the decision is exact in both). Range scans: `vistrack.envs.rays` (re-exported here).
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from fractions import Fraction
from typing import Any

import numpy as np
import pymunk

from vistrack.envs import spatial
from vistrack.envs.rays import RayCaster, cast_rays, ray_coefficients, ray_directions  # their former home

_ERR = 1e-15  # relative orientation error bound: > Shewchuk's ccwerrboundA = (3 + 16 eps) eps
QUICK_MARGIN = 1e-5  # pymunk quick-accept margin, relative to the obstacles' extent (>= 1 m)


class Occluders:
    """Obstacle edges prepared for vectorised sight tests (picklable; the pymunk part is rebuilt).

    Args:
        polygons: simple polygons, (n, 2) arrays in either orientation, pairwise disjoint.
        index: use the spatial index (default: `spatial.use_index` of the edge count).
    """

    def __init__(self, polygons: Sequence[np.ndarray], index: bool | None = None) -> None:
        polys = []
        for i, p in enumerate(polygons):
            arr = np.ascontiguousarray(p, dtype=np.float64)
            if arr.ndim != 2 or arr.shape[1] != 2 or len(arr) < 3 or not np.all(np.isfinite(arr)):
                raise ValueError(f"obstacle {i} must be a finite (n>=3, 2) array, got shape {arr.shape}")
            polys.append(arr)
        self.polygons: tuple[np.ndarray, ...] = tuple(polys)
        if polys:
            p = np.concatenate(polys)
            q = np.concatenate([np.roll(x, -1, axis=0) for x in polys])
        else:
            p = q = np.zeros((0, 2))
        self.starts = np.cumsum([0] + [len(x) for x in polys[:-1]]).astype(np.intp)
        self.edge_poly = np.repeat(np.arange(len(polys)), [len(x) for x in polys])
        self.px, self.py, self.qx, self.qy = (np.ascontiguousarray(c) for c in (p[:, 0], p[:, 1],
                                                                                 q[:, 0], q[:, 1]))
        self.lo = np.minimum(p, q)
        self.hi = np.maximum(p, q)
        # per polygon: its edges' range and its box (the exact fallback's and the index's filter)
        self.poly_start = np.concatenate([self.starts, [len(p)]]).astype(np.int64)
        self.plo = np.array([x.min(axis=0) for x in polys]).reshape(-1, 2)
        self.phi = np.array([x.max(axis=0) for x in polys]).reshape(-1, 2)
        self.index = spatial.use_index(len(p)) if index is None else bool(index)
        self._grids: tuple[spatial.Grid, spatial.Grid] | None = None
        extent = float(np.ptp(p, axis=0).max()) if len(p) else 1.0
        # chipmunk's swept-circle test loses ~sqrt(eps) * extent**2 / r: keep r well above that
        self.margin = QUICK_MARGIN * max(1.0, extent)
        self._space: pymunk.Space | None = None

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_space"] = None
        return state

    @property
    def n_edges(self) -> int:
        return len(self.px)

    def grids(self) -> tuple[spatial.Grid, spatial.Grid]:
        """(edge grid, polygon-box grid), built on first use (whether or not `index` is set)."""
        if self._grids is None:
            p = np.stack([self.px, self.py], axis=1)
            q = np.stack([self.qx, self.qy], axis=1)
            mag = float(np.abs(p).max()) if len(p) else 1.0
            self._grids = (spatial.segment_grid(p, q), spatial.box_grid(self.plo, self.phi, magnitude=mag))
        return self._grids

    @property
    def nbytes(self) -> int:
        """Bytes of the arrays kept (the edges, boxes and, once built, the grids)."""
        arrays = (self.px, self.py, self.qx, self.qy, self.lo, self.hi, self.starts, self.edge_poly,
                  self.poly_start, self.plo, self.phi)
        grids = sum(g.nbytes for g in self._grids) if self._grids is not None else 0
        return int(sum(a.nbytes for a in arrays)) + grids

    def space(self) -> pymunk.Space:
        """A static pymunk space of the obstacles (convex pieces), built on first use."""
        if self._space is None:
            from vistrack.envs.polygons import convex_pieces, signed_area

            space = pymunk.Space()
            for poly in self.polygons:
                ccw = poly if signed_area(poly) > 0 else poly[::-1]
                for piece in convex_pieces(ccw):
                    space.add(pymunk.Poly(space.static_body, [tuple(v) for v in piece]))
            self._space = space
        return self._space


ObstaclesLike = Any  # Occluders | TrackingMap | Sequence[np.ndarray]
_ALL = pymunk.ShapeFilter()


def as_occluders(obstacles: ObstaclesLike) -> Occluders:
    """An `Occluders` from an `Occluders`, a `TrackingMap` (cached on it) or a list of polygons
    (built for this call only, so without an index: one query costs less than building a grid)."""
    if isinstance(obstacles, Occluders):
        return obstacles
    occ = getattr(obstacles, "occluders", None)
    if isinstance(occ, Occluders):
        return occ
    return Occluders(obstacles, index=False)


def line_of_sight(a: Sequence[float] | np.ndarray, b: Sequence[float] | np.ndarray, obstacles: ObstaclesLike) -> bool:
    """Whether points `a` and `b` see each other (exact; see the module docstring)."""
    occ = as_occluders(obstacles)
    ax, ay = float(a[0]), float(a[1])
    bx, by = float(b[0]), float(b[1])
    if occ.n_edges == 0:
        return True
    space = occ.space()
    if (space.segment_query_first((ax, ay), (bx, by), occ.margin, _ALL) is None
            and not space.point_query((ax, ay), occ.margin, _ALL)):
        return True
    seg = np.array([[ax, ay]]), np.array([[bx, by]])
    return not bool(blocked(seg[0], seg[1], occ)[0])


def line_of_sight_many(a: np.ndarray, b: np.ndarray, obstacles: ObstaclesLike) -> np.ndarray:
    """(N,) bool: whether a[i] sees b[i]; `a` or `b` may be a single (2,) point."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    a, b = np.broadcast_arrays(np.atleast_2d(a), np.atleast_2d(b))
    return ~blocked(a, b, as_occluders(obstacles))


def visible_points(viewer: Sequence[float], points: np.ndarray, obstacles: ObstaclesLike) -> np.ndarray:
    """(N,) bool: which of `points` (N, 2) the point `viewer` sees."""
    return line_of_sight_many(np.asarray(viewer, dtype=np.float64), points, obstacles)


def _orient(ax: np.ndarray, ay: np.ndarray, bx: np.ndarray, by: np.ndarray,
            cx: np.ndarray, cy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Float orient(a, b, c) (> 0: counter-clockwise) and whether its sign is certain."""
    left = (ax - cx) * (by - cy)
    right = (ay - cy) * (bx - cx)
    det = left - right
    return det, np.abs(det) > _ERR * (np.abs(left) + np.abs(right))


def blocked(a: np.ndarray, b: np.ndarray, occ: Occluders) -> np.ndarray:
    """(N,) bool: whether segment a[i]-b[i] meets an obstacle interior. `a`, `b`: (N, 2).
    Through the spatial index where `occ.index` is set (the same answers, see the module)."""
    if occ.index and occ.n_edges and len(a):
        return _blocked_grid(a, b, occ)
    return blocked_brute(a, b, occ)


def _blocked_grid(a: np.ndarray, b: np.ndarray, occ: Occluders) -> np.ndarray:
    from vistrack.envs.grid_sight import blocked_grid

    a = np.ascontiguousarray(a, dtype=np.float64)
    b = np.ascontiguousarray(b, dtype=np.float64)
    egrid, pgrid = occ.grids()
    out, unsure = blocked_grid(a, b, occ.px, occ.py, occ.qx, occ.qy, occ.lo, occ.hi, occ.poly_start,
                               occ.plo, occ.phi, _ERR, egrid.arrays, pgrid.arrays)
    for r in np.flatnonzero(unsure):
        out[r] = _exact_blocked(a[r], b[r], occ)
    return out


def blocked_brute(a: np.ndarray, b: np.ndarray, occ: Occluders) -> np.ndarray:
    """`blocked` by the vectorised test of every segment against every edge (the reference)."""
    n = len(a)
    out = np.zeros(n, dtype=bool)
    if occ.n_edges == 0 or n == 0:
        return out
    ax, ay = a[:, :1], a[:, 1:2]
    bx, by = b[:, :1], b[:, 1:2]
    px, py, qx, qy = occ.px, occ.py, occ.qx, occ.qy
    # edges whose bounding box meets the segment's: the only ones that can touch it
    near = ((np.minimum(ax, bx) <= occ.hi[:, 0]) & (np.maximum(ax, bx) >= occ.lo[:, 0])
            & (np.minimum(ay, by) <= occ.hi[:, 1]) & (np.maximum(ay, by) >= occ.lo[:, 1]))
    o1, c1 = _orient(ax, ay, bx, by, px, py)
    o2, c2 = _orient(ax, ay, bx, by, qx, qy)
    o3, c3 = _orient(px, py, qx, qy, ax, ay)
    o4, c4 = _orient(px, py, qx, qy, bx, by)
    straddle = (py > ay) != (qy > ay)  # edges the horizontal ray from a may cross (winding number)
    unsure = (near & ~(c1 & c2 & c3 & c4)) | (straddle & ~c3)
    cross = near & ((o1 > 0) != (o2 > 0)) & ((o3 > 0) != (o4 > 0))
    out |= cross.any(axis=1)
    # no crossing and no touching: the whole segment is inside an obstacle iff `a` is
    up = qy > ay
    wind = ((straddle & up & (o3 > 0)).astype(np.int32)
            - (straddle & ~up & (o3 < 0)).astype(np.int32))
    inside = (np.add.reduceat(wind, occ.starts, axis=1) != 0).any(axis=1)
    out |= inside
    rows = np.flatnonzero(unsure.any(axis=1))
    for r in rows:
        out[r] = _exact_blocked(a[r], b[r], occ)
    return out


# ---------------------------------------------------------------- exact fallback
# Floats are dyadic rationals, so one power-of-two scale turns every coordinate of a query into
# an exact Python int; orientations are then exact integer determinants.

Pt = tuple[int, int]


def _iorient(a: Pt, b: Pt, c: Pt) -> int:
    d = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
    return (d > 0) - (d < 0)


def _within(p: Pt, a: Pt, b: Pt) -> bool:
    """p (collinear with a-b, checked by the caller) lies on the closed segment a-b."""
    return min(a[0], b[0]) <= p[0] <= max(a[0], b[0]) and min(a[1], b[1]) <= p[1] <= max(a[1], b[1])


def _strictly_inside(m: Pt, poly: list[Pt]) -> bool:
    """m in the open interior of a simple polygon (False on its boundary); winding number."""
    wn = 0
    k = len(poly)
    for i in range(k):
        p, q = poly[i], poly[(i + 1) % k]
        o = _iorient(p, q, m)
        if o == 0 and _within(m, p, q):
            return False
        if p[1] <= m[1] < q[1] and o > 0:
            wn += 1
        elif q[1] <= m[1] < p[1] and o < 0:
            wn -= 1
    return wn != 0


def _exact_blocked_poly(a: Pt, b: Pt, poly: list[Pt]) -> bool:
    """Segment a-b meets the interior of `poly` (all integer coordinates)."""
    if a == b:
        return _strictly_inside(a, poly)
    ts = {Fraction(0), Fraction(1)}
    dx, dy = b[0] - a[0], b[1] - a[1]
    den = dx * dx + dy * dy
    k = len(poly)
    for i in range(k):
        p, q = poly[i], poly[(i + 1) % k]
        o1, o2 = _iorient(a, b, p), _iorient(a, b, q)
        if o1 * o2 < 0 and _iorient(p, q, a) * _iorient(p, q, b) < 0:
            return True  # proper crossing of an edge: the segment enters the interior
        if o1 == 0 and _within(p, a, b):
            ts.add(Fraction((p[0] - a[0]) * dx + (p[1] - a[1]) * dy, den))
    # between consecutive touching points the open piece misses the boundary: test its midpoint
    cuts = sorted(ts)
    for t0, t1 in itertools.pairwise(cuts):
        t = (t0 + t1) / 2
        num, den_t = t.numerator, t.denominator
        mid = (a[0] * den_t + num * dx, a[1] * den_t + num * dy)
        if _strictly_inside(mid, [(x * den_t, y * den_t) for x, y in poly]):
            return True
    return False


def _exact_blocked(a: np.ndarray, b: np.ndarray, occ: Occluders) -> bool:
    lo = np.minimum(a, b)
    hi = np.maximum(a, b)
    # only polygons whose box meets the segment's can touch or hold it
    meets = np.flatnonzero(np.all(hi >= occ.plo, axis=1) & np.all(lo <= occ.phi, axis=1))
    for k in meets:
        poly = occ.polygons[k]
        ratios = [float(v).as_integer_ratio() for v in (*a, *b, *poly.ravel())]
        scale = max(d for _, d in ratios)  # all powers of two: the max is their lcm
        ints = [n * (scale // d) for n, d in ratios]
        pts = list(zip(ints[0::2], ints[1::2], strict=True))
        if _exact_blocked_poly(pts[0], pts[1], pts[2:]):
            return True
    return False


__all__ = ["Occluders", "RayCaster", "as_occluders", "blocked", "blocked_brute", "cast_rays", "line_of_sight",
           "line_of_sight_many", "ray_coefficients", "ray_directions", "visible_points"]
