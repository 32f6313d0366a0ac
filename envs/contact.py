"""Exact contact queries of a disc against the static map: our own narrow phase, pymunk-free.

Frame and units as in `vistrack.envs.state`. The map's obstacles are split into convex pieces
(`TrackingMap.pieces`) and the bounds into four wall segments; together they are the *shapes*
of a `ContactGeometry`, in one canonical order (pieces in map order, then the walls bottom,
right, top, left).

Why our own: pymunk 7.3's spatial index ignores the radius of a swept-circle query
(`Space.segment_query_first(a, b, radius)` skips every shape whose bounding box the centre line
misses), so an agent closer than its radius to a wall it approaches at a grazing angle went
through the face test unseen; pymunk 7.4 fixed the index. The per-shape narrow phase was the
same in both releases. Motion must not depend on the release, so the world asks pymunk only for
candidates (`Space.bb_query`, correct in both) and decides every contact here, with exactly
Chipmunk's per-shape definitions (cpPolyShapeSegmentQuery, cpSegmentShapeSegmentQuery,
CircleSegmentQuery, cpShapeSegmentQuery's start-inside test, PolyPointQuery), evaluated in the
same floating-point operations in the same order. On pymunk 7.4 the moves are therefore the old
ones; where several shapes tie for the first contact, the lowest canonical index wins (pymunk
took the first one its tree visited).

Every function below is plain float arithmetic on flat float64 arrays (indexed ``a[i][j]``, so
nested lists work too), so `vistrack.envs.batch`
compiles the very same source with numba for its batched kernels: the scalar world and the batch
share these primitives, while their loops and broad phases are written separately (and compared
by the differential tests). Keep them numba-compatible: no Python objects, no exceptions, no
division that can meet a zero.

Flat layout (`ContactGeometry`): shape k < n_polys is the convex polygon with vertices
``verts[start[k]:start[k+1]]`` (counter-clockwise, as pymunk's convex hull orders them) and face
normals ``normals[...]`` (normal i belongs to the face from vertex i-1 to vertex i); shape
n_polys + w is wall segment w from ``walls[w, 0:2]`` to ``walls[w, 2:4]`` with normal
``walls[w, 4:6]``. ``bbs[k]`` is the shape's (xmin, ymin, xmax, ymax).
"""

from __future__ import annotations

import math
import sys
from typing import Any

import numpy as np
import pymunk

from vistrack.envs.state import TrackingMap

Arrays = Any
"""The shape tables: numpy arrays, or the same as nested lists (`World` passes lists: faster
interpreted queries)."""

DBL_MIN = sys.float_info.min  # Chipmunk's CPFLOAT_MIN: cpvnormalize divides by (length + this)
MAGIC_EPSILON = 1e-5  # Chipmunk: below this distance the gradient is the face normal
PARALLEL = 10e-6  # Chipmunk skips a face when the motion's normal component is below this (m)


class ContactGeometry:
    """The map's shapes in the flat layout of the module docstring (built once per map).

    Args:
        tmap: the map.
    """

    def __init__(self, tmap: TrackingMap) -> None:
        polys = []
        for pieces in tmap.pieces:
            for piece in pieces:
                # pymunk's convex hull fixes the vertex order (and drops collinear vertices);
                # the hull code is the same in every pymunk 7 release
                hull = pymunk.Poly(None, [(float(v[0]), float(v[1])) for v in piece]).get_vertices()
                polys.append(np.array([(v.x, v.y) for v in hull], dtype=np.float64))
        self.n_polys = len(polys)
        counts = [len(p) for p in polys]
        self.start = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        self.verts = np.concatenate(polys) if polys else np.zeros((0, 2))
        self.normals = np.zeros_like(self.verts)
        for k, p in enumerate(polys):
            for i in range(len(p)):
                nx, ny = face_normal(p[i - 1, 0], p[i - 1, 1], p[i, 0], p[i, 1])
                self.normals[self.start[k] + i] = (nx, ny)
        walls = []
        if tmap.bounds is not None:
            x0, y0, x1, y1 = tmap.bounds
            for (ax, ay), (bx, by) in (((x0, y0), (x1, y0)), ((x1, y0), (x1, y1)),
                                       ((x1, y1), (x0, y1)), ((x0, y1), (x0, y0))):
                nx, ny = face_normal(ax, ay, bx, by)
                walls.append((ax, ay, bx, by, nx, ny))
        self.walls = np.array(walls, dtype=np.float64).reshape(-1, 6)
        self.n_shapes = self.n_polys + len(self.walls)
        bbs = [(p[:, 0].min(), p[:, 1].min(), p[:, 0].max(), p[:, 1].max()) for p in polys]
        bbs += [(min(w[0], w[2]), min(w[1], w[3]), max(w[0], w[2]), max(w[1], w[3])) for w in walls]
        self.bbs = np.array(bbs, dtype=np.float64).reshape(-1, 4)
        self.bounds = tmap.bounds

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(verts, normals, start, walls): the flat arrays every query takes (numba's form)."""
        return self.verts, self.normals, self.start, self.walls

    def lists(self) -> tuple[list, list, list, list]:
        """The same as nested Python lists of floats: the fast form for interpreted queries
        (indexing a list gives a Python float; indexing an array, a slower numpy scalar)."""
        return self.verts.tolist(), self.normals.tolist(), self.start.tolist(), self.walls.tolist()


# ---------------------------------------------------------------- Chipmunk's vector helpers

def face_normal(ax: float, ay: float, bx: float, by: float) -> tuple[float, float]:
    """cpvnormalize(cpvrperp(b - a)): the outward normal of a counter-clockwise face a -> b."""
    vx, vy = by - ay, -(bx - ax)
    k = 1.0 / (math.sqrt(vx * vx + vy * vy) + DBL_MIN)
    return vx * k, vy * k


def closest_on_segment(px: float, py: float, ax: float, ay: float, bx: float,
                       by: float) -> tuple[float, float]:
    """cpClosetPointOnSegment(p, a, b)."""
    dx, dy = ax - bx, ay - by
    t = (dx * (px - bx) + dy * (py - by)) / (dx * dx + dy * dy)
    t = max(0.0, min(t, 1.0))
    return bx + dx * t, by + dy * t


def circle_query(cx: float, cy: float, ax: float, ay: float, bx: float, by: float,
                 r: float) -> tuple[float, float, float]:
    """CircleSegmentQuery: first alpha in [0, 1] at which the disc swept a -> b touches the
    point c, with the contact normal; alpha 1.0 (no hit) otherwise."""
    dax, day = ax - cx, ay - cy
    dbx, dby = bx - cx, by - cy
    aa = dax * dax + day * day
    ab = dax * dbx + day * dby
    qa = aa - 2.0 * ab + (dbx * dbx + dby * dby)
    qb = ab - aa
    det = qb * qb - qa * (aa - r * r)
    if det >= 0.0 and qa != 0.0:  # qa == 0: C divides by zero and gets no t in [0, 1]
        t = (-qb - math.sqrt(det)) / qa
        if 0.0 <= t <= 1.0:
            mx, my = dax * (1.0 - t) + dbx * t, day * (1.0 - t) + dby * t
            k = 1.0 / (math.sqrt(mx * mx + my * my) + DBL_MIN)
            return t, mx * k, my * k
    return 1.0, 0.0, 0.0


# ---------------------------------------------------------------- point queries

def poly_point_query(verts: np.ndarray, normals: np.ndarray, s0: int, s1: int, px: float,
                     py: float) -> tuple[float, float, float, float, float]:
    """PolyPointQuery of polygon verts[s0:s1]: (signed distance, closest point, gradient)."""
    count = s1 - s0
    v0x, v0y = verts[s1 - 1][0], verts[s1 - 1][1]
    min_d = math.inf
    min_d2 = math.inf
    cx = cy = gx = gy = nx = ny = 0.0
    outside = False
    for i in range(count):
        v1x, v1y = verts[s0 + i][0], verts[s0 + i][1]
        if normals[s0 + i][0] * (px - v1x) + normals[s0 + i][1] * (py - v1y) > 0.0:
            outside = True
        qx, qy = closest_on_segment(px, py, v0x, v0y, v1x, v1y)
        ex, ey = px - qx, py - qy
        d2 = ex * ex + ey * ey
        if d2 < min_d2:
            min_d2 = d2
            d = math.sqrt(d2)
            if d < min_d:
                min_d, cx, cy = d, qx, qy
                nx, ny = normals[s0 + i][0], normals[s0 + i][1]
        v0x, v0y = v1x, v1y
    dist = min_d if outside else -min_d
    if min_d > MAGIC_EPSILON:
        k = 1.0 / dist
        gx, gy = (px - cx) * k, (py - cy) * k
    else:
        gx, gy = nx, ny
    return dist, cx, cy, gx, gy


def wall_point_query(walls: np.ndarray, w: int, px: float,
                     py: float) -> tuple[float, float, float, float, float]:
    """cpSegmentShapePointQuery of wall w (radius 0): (distance, closest point, gradient)."""
    cx, cy = closest_on_segment(px, py, walls[w][0], walls[w][1], walls[w][2], walls[w][3])
    ex, ey = px - cx, py - cy
    d = math.sqrt(ex * ex + ey * ey)
    if d > MAGIC_EPSILON:
        k = 1.0 / d
        return d, cx, cy, ex * k, ey * k
    return d, cx, cy, walls[w][4], walls[w][5]


def point_query(verts: Arrays, normals: Arrays, start: Arrays, walls: Arrays,
                k: int, px: float, py: float) -> tuple[float, float, float, float, float]:
    """Point query of shape k (a polygon or a wall): (distance, closest point, gradient)."""
    n_polys = len(start) - 1
    if k < n_polys:
        return poly_point_query(verts, normals, start[k], start[k + 1], px, py)
    return wall_point_query(walls, k - n_polys, px, py)


# ---------------------------------------------------------------- swept-disc queries

def poly_segment_query(verts: np.ndarray, normals: np.ndarray, s0: int, s1: int, ax: float,
                       ay: float, bx: float, by: float, r: float) -> tuple[float, float, float]:
    """cpPolyShapeSegmentQuery (polygon radius 0, query radius r): (alpha, normal); 1.0: none."""
    count = s1 - s0
    alpha, hx, hy = 1.0, 0.0, 0.0
    for i in range(count):
        nx, ny = normals[s0 + i][0], normals[s0 + i][1]
        v0x, v0y = verts[s0 + i][0], verts[s0 + i][1]
        an = ax * nx + ay * ny
        d = an - (v0x * nx + v0y * ny) - r
        if d < 0.0:
            continue
        bn = bx * nx + by * ny
        if -PARALLEL < an - bn < PARALLEL:
            continue
        t = d / (an - bn)
        if t < 0.0 or 1.0 < t:
            continue
        mx, my = ax * (1.0 - t) + bx * t, ay * (1.0 - t) + by * t
        dt = nx * my - ny * mx
        j = s0 + (i - 1 + count) % count
        dt_min = nx * verts[j][1] - ny * verts[j][0]
        dt_max = nx * v0y - ny * v0x
        if dt_min <= dt <= dt_max:
            alpha, hx, hy = t, nx, ny  # Chipmunk keeps the last such face
    if r > 0.0:
        for i in range(count):
            t, cnx, cny = circle_query(verts[s0 + i][0], verts[s0 + i][1], ax, ay, bx, by, r)
            if t < alpha:
                alpha, hx, hy = t, cnx, cny
    return alpha, hx, hy


def wall_segment_query(walls: np.ndarray, w: int, ax: float, ay: float, bx: float, by: float,
                       r: float) -> tuple[float, float, float]:
    """cpSegmentShapeSegmentQuery of wall w (radius 0), query radius r: (alpha, normal)."""
    tax, tay, tbx, tby, nx, ny = (walls[w][0], walls[w][1], walls[w][2], walls[w][3], walls[w][4],
                                  walls[w][5])
    d = (tax - ax) * nx + (tay - ay) * ny
    fx, fy = (-nx, -ny) if d > 0.0 else (nx, ny)
    ox, oy = fx * r - ax, fy * r - ay
    sax, say, sbx, sby = tax + ox, tay + oy, tbx + ox, tby + oy
    ex, ey = bx - ax, by - ay
    if (ex * say - ey * sax) * (ex * sby - ey * sbx) <= 0.0:
        d_off = d + (-r if d > 0.0 else r)
        ad = -d_off
        bd = (ex * nx + ey * ny) - d_off
        if ad * bd < 0.0:
            return ad / (ad - bd), fx, fy
        return 1.0, 0.0, 0.0
    if r != 0.0:
        t1, n1x, n1y = circle_query(tax, tay, ax, ay, bx, by, r)
        t2, n2x, n2y = circle_query(tbx, tby, ax, ay, bx, by, r)
        if t1 < t2:
            return t1, n1x, n1y
        return t2, n2x, n2y
    return 1.0, 0.0, 0.0


def shape_segment_query(verts: Arrays, normals: Arrays, start: Arrays,
                        walls: Arrays, k: int, ax: float, ay: float, bx: float, by: float,
                        r: float) -> tuple[float, float, float]:
    """cpShapeSegmentQuery of shape k: a start within r of the shape is a hit at alpha 0 with
    the normal from the nearest point; otherwise the shape's own query. (alpha, normal)."""
    dist, cx, cy, _, _ = point_query(verts, normals, start, walls, k, ax, ay)
    if dist <= r:
        ex, ey = ax - cx, ay - cy
        s = 1.0 / (math.sqrt(ex * ex + ey * ey) + DBL_MIN)
        return 0.0, ex * s, ey * s
    n_polys = len(start) - 1
    if k < n_polys:
        return poly_segment_query(verts, normals, start[k], start[k + 1], ax, ay, bx, by, r)
    return wall_segment_query(walls, k - n_polys, ax, ay, bx, by, r)
