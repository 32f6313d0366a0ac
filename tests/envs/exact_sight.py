"""Line of sight decided in exact rational arithmetic: the tests' referee where shapely is unsure.

Independent of `vistrack.envs.visibility` (no code shared). Definition as the env's: a segment
sees when no point of it lies in an obstacle's open interior. Exact method: cut the segment at
every parameter where it meets an edge of the polygon (all in `fractions.Fraction`, floats being
dyadic rationals), then the segment meets the interior iff the midpoint of some piece is strictly
inside (on no edge, odd crossing number). GEOS (shapely) computes intersection nodes in floats:
a sight line passing within ~1e-15 m of a sharp vertex can be judged clear when it crosses the
tip of the obstacle, so `sees` uses shapely and asks this referee when a vertex is that close.
"""

from __future__ import annotations

from collections.abc import Sequence
from fractions import Fraction

import numpy as np
import shapely
from shapely.geometry import LineString, Polygon

NEAR = 1e-9
"""Distance (m) from the sight segment to a vertex under which shapely's verdict is re-decided."""

Pt = tuple[Fraction, Fraction]


def _orient(p: Pt, q: Pt, r: Pt) -> Fraction:
    return (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])


def _on_edge(p: Pt, q: Pt, r: Pt) -> bool:
    return (_orient(p, q, r) == 0 and min(p[0], q[0]) <= r[0] <= max(p[0], q[0])
            and min(p[1], q[1]) <= r[1] <= max(p[1], q[1]))


def _strictly_inside(poly: list[Pt], r: Pt) -> bool:
    edges = list(zip(poly, poly[1:] + poly[:1], strict=True))
    if any(_on_edge(p, q, r) for p, q in edges):
        return False
    inside = False
    for p, q in edges:  # crossing number of the ray to +x
        if (p[1] > r[1]) != (q[1] > r[1]):
            x = p[0] + (r[1] - p[1]) * (q[0] - p[0]) / (q[1] - p[1])
            inside ^= x > r[0]
    return inside


def _cuts(a: Pt, b: Pt, poly: list[Pt]) -> set[Fraction]:
    """Parameters t in [0, 1] of a + t (b - a) where the segment meets an edge."""
    ts = {Fraction(0), Fraction(1)}
    d = (b[0] - a[0], b[1] - a[1])
    dd = d[0] * d[0] + d[1] * d[1]
    for p, q in zip(poly, poly[1:] + poly[:1], strict=True):
        oa, ob = _orient(p, q, a), _orient(p, q, b)
        if oa == ob == 0:  # collinear: the edge's ends cut the segment
            ts.update(t for t in ((((v[0] - a[0]) * d[0] + (v[1] - a[1]) * d[1]) / dd) for v in (p, q))
                      if 0 <= t <= 1)
        elif oa != ob:
            t = oa / (oa - ob)
            x = (a[0] + t * d[0], a[1] + t * d[1])
            if 0 <= t <= 1 and _on_edge(p, q, x):
                ts.add(t)
    return ts


def exact_sees(a: Sequence[float], b: Sequence[float], polygons: Sequence[np.ndarray]) -> bool:
    """Whether the segment a-b meets no obstacle's open interior, decided exactly."""
    fa: Pt = (Fraction(float(a[0])), Fraction(float(a[1])))
    fb: Pt = (Fraction(float(b[0])), Fraction(float(b[1])))
    for poly in polygons:
        fp = [(Fraction(float(x)), Fraction(float(y))) for x, y in poly]
        if fa == fb:
            if _strictly_inside(fp, fa):
                return False
            continue
        ts = sorted(_cuts(fa, fb, fp))
        for t0, t1 in zip(ts, ts[1:], strict=False):
            t = (t0 + t1) / 2
            if _strictly_inside(fp, (fa[0] + t * (fb[0] - fa[0]), fa[1] + t * (fb[1] - fa[1]))):
                return False
    return True


def sees(a: np.ndarray, b: np.ndarray, polygons: Sequence[np.ndarray]) -> bool:
    """shapely's verdict (interiors meet: relate pattern T********), re-decided by `exact_sees`
    where a vertex lies within `NEAR` of the segment or the segment is a point."""
    if np.array_equal(a, b):
        return exact_sees(a, b, polygons)
    seg = LineString([a, b])
    verts = np.concatenate([np.asarray(p, dtype=float) for p in polygons])
    if (shapely.distance(shapely.points(verts), seg) < NEAR).any():
        return exact_sees(a, b, polygons)
    return not any(seg.relate_pattern(Polygon(p), "T********") for p in polygons)
