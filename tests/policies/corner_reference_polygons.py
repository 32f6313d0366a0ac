"""Convex polygon primitives for the corner reference solver (tests only).

Polygons are (m, 2) float arrays of vertices in counter-clockwise order; m = 0 is the empty set, m = 1 a
point and m = 2 a segment. Operations are exact up to rounding and never let a rounding error reorder a
polygon's own edges (a reordering translates the whole sum polygon by an edge).
"""

from __future__ import annotations

import math

import numpy as np

_EPS = 1e-12


def _nxt(v: np.ndarray) -> np.ndarray:
    """The array shifted by one (cyclic successor of each row); np.roll is slow on small arrays."""
    return np.concatenate((v[1:], v[:1]))


def _clean(v: np.ndarray) -> np.ndarray:
    """Drop repeated vertices and vertices where the boundary goes straight on (never a fold-back)."""
    if len(v) < 2:
        return v
    scale = _EPS * (1.0 + abs(v[0, 0]) + abs(v[0, 1]))
    e = _nxt(v) - v
    ex, ey = e[:, 0], e[:, 1]
    distinct = np.abs(ex) + np.abs(ey) > scale
    if not distinct.all():
        v = v[distinct] if distinct.any() else v[:1]
        if len(v) < 3:
            return v
        e = _nxt(v) - v
        ex, ey = e[:, 0], e[:, 1]
    if len(v) < 3:
        return v
    px, py = np.concatenate((ex[-1:], ex[:-1])), np.concatenate((ey[-1:], ey[:-1]))
    cross = px * ey - py * ex
    # sin(turn) below 1e-7: rounding-level turns, whose edges are merged (shrinks by a negligible sliver)
    straight = (cross * cross <= 1e-14 * (px * px + py * py) * (ex * ex + ey * ey)) & (
        px * ex + py * ey > 0.0
    )
    return v[~straight] if straight.any() else v


def clip(v: np.ndarray, nrm: np.ndarray) -> np.ndarray:
    """Intersection of a convex polygon with the half-plane nrm . x >= 0 (a line through O)."""
    if len(v) == 0:
        return v
    d = v @ nrm
    if d.min() >= 0.0:
        return v
    if d.max() < 0.0:
        return v[:0]
    inside = d >= 0.0
    d_next = _nxt(d)
    cross = inside != _nxt(inside)
    s = np.zeros_like(d)
    s[cross] = d[cross] / (d[cross] - d_next[cross])
    both = np.empty((len(v), 2, 2))
    both[:, 0] = v
    both[:, 1] = v + s[:, None] * (_nxt(v) - v)
    mask = np.empty((len(v), 2), dtype=bool)
    mask[:, 0] = inside
    mask[:, 1] = cross
    return _clean(both[mask])


def edges(p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Topmost vertex, edges walked from it, and their angles in [-pi, pi) made non-decreasing."""
    top = int(np.argmax(p[:, 1]))
    p = np.concatenate((p[top:], p[:top]))
    e = _nxt(p) - p
    a = np.mod(np.arctan2(e[:, 1], e[:, 0]) + math.pi, 2.0 * math.pi) - math.pi
    return p[0], e, np.maximum.accumulate(a)


def minkowski(v: np.ndarray, disc: tuple[np.ndarray, np.ndarray, np.ndarray]) -> np.ndarray:
    """Minkowski sum of a convex polygon (possibly a point or a segment) and a convex polygon.

    ``disc`` is the other polygon's :func:`_edges`. Both edge sequences are walked from their topmost vertex
    (the support point in direction +y), keeping each polygon's own cyclic order and merging the two by edge
    angle; rounding-level non-monotone angles are flattened rather than re-sorted, so a rounding error never
    reorders a polygon's own edges.
    """
    s2, e2, a2 = disc
    if len(v) == 1:
        return v[0] + s2 + np.concatenate((np.zeros((1, 2)), np.cumsum(e2[:-1], axis=0)))
    s1, e1, a1 = edges(v)
    e = np.concatenate((e1, e2))[np.argsort(np.concatenate((a1, a2)), kind="stable")]
    out = s1 + s2 + np.concatenate((np.zeros((1, 2)), np.cumsum(e[:-1], axis=0)))
    return _clean(out)


def project(poly: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Nearest point of a convex polygon (possibly a point or a segment) to x."""
    a = poly
    b = _nxt(poly)
    d = b - a
    dd = (d * d).sum(axis=1)
    s = np.clip(((x - a) * d).sum(axis=1) / np.where(dd > 0.0, dd, 1.0), 0.0, 1.0)
    cand = a + s[:, None] * d
    if len(poly) >= 3 and ((d[:, 0] * (x - a)[:, 1] - d[:, 1] * (x - a)[:, 0]) >= 0.0).all():
        return x
    return cand[np.argmin(((cand - x) ** 2).sum(axis=1))]
