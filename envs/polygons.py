"""Polygon helpers of maps, physics and sight: orientation, convexity and convex decomposition.

Polygons are (n, 2) float arrays in world coordinates (m); counter-clockwise (CCW) is positive.
"""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry import Polygon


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

