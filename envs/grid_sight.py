"""Compiled line of sight through the edge grid of `vistrack.envs.spatial` (`blocked_grid`):
the decision of `vistrack.envs.visibility.blocked` on the candidates of the cells along each
segment. Frame: world coordinates. Imported where an index is in use (it loads numba).
"""

from __future__ import annotations

import numba
import numpy as np

from vistrack.envs.grid_kernels import _cell_of, _is_far, segment_cells


@numba.njit(cache=True, inline="always")
def _orient(ax, ay, bx, by, cx, cy, err):  # pragma: no cover - compiled
    left = (ax - cx) * (by - cy)
    right = (ay - cy) * (bx - cx)
    det = left - right
    return det, abs(det) > err * (abs(left) + abs(right))


@numba.njit(cache=True, inline="always")
def _edge_test(e, ax, ay, bx, by, px, py, qx, qy, lo, hi, err):  # pragma: no cover - compiled
    """0: edge e neither crosses nor (maybe) touches segment a-b; 1: a certain proper crossing;
    2: an uncertain sign (the exact test decides). As `visibility.blocked`, edge by edge."""
    if not (min(ax, bx) <= hi[e, 0] and max(ax, bx) >= lo[e, 0] and min(ay, by) <= hi[e, 1]
            and max(ay, by) >= lo[e, 1]):
        return 0
    o1, c1 = _orient(ax, ay, bx, by, px[e], py[e], err)
    o2, c2 = _orient(ax, ay, bx, by, qx[e], qy[e], err)
    o3, c3 = _orient(px[e], py[e], qx[e], qy[e], ax, ay, err)
    o4, c4 = _orient(px[e], py[e], qx[e], qy[e], bx, by, err)
    if not (c1 and c2 and c3 and c4):
        return 2
    if ((o1 > 0) != (o2 > 0)) and ((o3 > 0) != (o4 > 0)):
        return 1
    return 0


@numba.njit(cache=True, inline="always")
def _winding(ax, ay, e0, e1, px, py, qx, qy, err):  # pragma: no cover - compiled
    """(winding number of edges e0..e1-1 around a, certain): the horizontal-ray count of
    `visibility.blocked`."""
    wind = 0
    for e in range(e0, e1):
        if (py[e] > ay) != (qy[e] > ay):
            o3, c3 = _orient(px[e], py[e], qx[e], qy[e], ax, ay, err)
            if not c3:
                return 0, False
            if qy[e] > ay:
                if o3 > 0:
                    wind += 1
            elif o3 < 0:
                wind -= 1
    return wind, True


@numba.njit(cache=True)
def _crossing(ax, ay, bx, by, far, px, py, qx, qy, lo, hi, err, egrid, cells):  # pragma: no cover
    """`_edge_test`'s first nonzero verdict over the segment's candidate edges (every edge when
    `far`), else 0."""
    e_meta, e_dims, e_start, e_items = egrid
    if far:
        for e in range(len(px)):
            state = _edge_test(e, ax, ay, bx, by, px, py, qx, qy, lo, hi, err)
            if state:
                return state
        return 0
    m = segment_cells(ax, ay, bx, by, e_meta, e_dims, cells)
    for k in range(m):
        c = cells[k]
        for s in range(e_start[c], e_start[c + 1]):
            state = _edge_test(e_items[s], ax, ay, bx, by, px, py, qx, qy, lo, hi, err)
            if state:
                return state
    return 0


@numba.njit(cache=True)
def _inside(ax, ay, far, px, py, qx, qy, poly_start, plo, phi, err, pgrid):  # pragma: no cover
    """1: a lies inside an obstacle; 0: in none; 2: a sign is uncertain. Candidates: the
    polygons of a's cell whose box holds a (every polygon when `far`)."""
    p_meta, p_dims, p_start, p_items = pgrid
    if far:
        first, last = 0, len(poly_start) - 1
    else:
        ci = _cell_of(ax, p_meta[0], p_meta[2], p_dims[0])
        cj = _cell_of(ay, p_meta[1], p_meta[2], p_dims[1])
        if ci < 0 or cj < 0:
            return 0  # outside every obstacle's box
        c = cj * p_dims[0] + ci
        first, last = p_start[c], p_start[c + 1]
    for s in range(first, last):
        poly = s if far else p_items[s]
        if not (plo[poly, 0] <= ax <= phi[poly, 0] and plo[poly, 1] <= ay <= phi[poly, 1]):
            continue
        wind, sure = _winding(ax, ay, poly_start[poly], poly_start[poly + 1], px, py, qx, qy, err)
        if not sure:
            return 2
        if wind != 0:
            return 1
    return 0


@numba.njit(cache=True)
def blocked_grid(a, b, px, py, qx, qy, lo, hi, poly_start, plo, phi, err, egrid, pgrid
                 ):  # pragma: no cover - compiled
    """(blocked, unsure), (N,) bool each, for segments a[i]-b[i]: the decision of
    `visibility.blocked` (unsure rows need the exact test; `blocked` is exact elsewhere).

    Candidates: the edges of the cells within tol of the segment (every edge that touches the
    closed segment is among them, see `vistrack.envs.grid_kernels`), then, if none crosses or
    touches it, the polygons whose box holds a (`pgrid`: polygon boxes). Without a touch the
    segment is inside an obstacle iff `a` is, and only a polygon whose box holds `a` can hold it,
    so the answer is the brute force's; rows with an uncertain sign go to the exact test in both.
    """
    e_meta, e_dims = egrid[0], egrid[1]
    n = len(a)
    out = np.zeros(n, dtype=np.bool_)
    unsure = np.zeros(n, dtype=np.bool_)
    cells = np.empty(3 * (e_dims[0] + e_dims[1]) + 8, dtype=np.int64)
    for i in range(n):
        ax, ay, bx, by = a[i, 0], a[i, 1], b[i, 0], b[i, 1]
        far = _is_far(ax, ay, e_meta) or _is_far(bx, by, e_meta)
        state = _crossing(ax, ay, bx, by, far, px, py, qx, qy, lo, hi, err, egrid, cells)
        if state == 0:
            state = _inside(ax, ay, far, px, py, qx, qy, poly_start, plo, phi, err, pgrid)
        out[i] = state == 1
        unsure[i] = state == 2
    return out, unsure
