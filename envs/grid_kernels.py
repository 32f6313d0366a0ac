"""Compiled queries of the grids of `vistrack.envs.spatial`: cell walks, range scans, nearest
corners, broad phase (line of sight: `vistrack.envs.grid_sight`). Each returns exactly what its
brute force returns (the argument is in each docstring).

Frame: the grid's (see `vistrack.envs.spatial`). Every query first gathers candidates from the
cells its geometry comes within ``tol`` of, then evaluates the brute force's own per-item
arithmetic on them. Queries farther than `FAR` grid magnitudes from the origin (where the float
error bounds below no longer sit far under ``tol``) run the brute force over every item.
Imported only where an index is in use (it loads numba; kernels compile once per machine).

Error bounds used below (unit directions, |den| > 1e-6 |e| as `RayCaster` requires, coordinates
and origins at most M in magnitude): a computed ray-edge parameter t or u |e| is within
1.1e-9 M of the exact one; a cell index is off by at most float rounding of (x - x0) / h, far
below ``tol`` = 1e-6 M.
"""

from __future__ import annotations

import numba
import numpy as np

from vistrack.envs.spatial import TOL

FAR = 100.0  # query coordinates beyond FAR x the grid's magnitude use the brute force


@numba.njit(cache=True, inline="always")
def _cell_range(lo, hi, origin, h, n):  # pragma: no cover - compiled
    """Cells [i0, i1] that the interval [lo, hi] meets (i0 > i1: none)."""
    a = (lo - origin) / h
    b = (hi - origin) / h
    if b < 0.0 or a >= n:
        return 1, 0
    i0 = 0 if a < 0.0 else int(np.floor(a))
    i1 = n - 1 if b >= n else int(np.floor(b))
    return i0, min(i1, n - 1)


@numba.njit(cache=True, inline="always")
def _rows_mul(va, vb, tol, vo, inv_h, nv):  # pragma: no cover - compiled
    """Cells across a slab that a path from minor coordinate va to vb, widened by tol, meets
    (segments and rays share it, so the segment coverage test checks both). With the cell
    side's reciprocal: the range is widened by tol, far more than the last-bit difference of
    multiplying by 1 / h instead of dividing."""
    a = (min(va, vb) - tol - vo) * inv_h
    b = (max(va, vb) + tol - vo) * inv_h
    if b < 0.0 or a >= nv:
        return 1, 0
    i0 = 0 if a < 0.0 else int(np.floor(a))
    i1 = nv - 1 if b >= nv else int(np.floor(b))
    return i0, min(i1, nv - 1)


@numba.njit(cache=True, inline="always")
def _cell_of(x, origin, h, n):  # pragma: no cover - compiled
    """The cell index holding coordinate x, -1 outside the grid."""
    a = (x - origin) / h
    if a < 0.0 or a >= n:
        return -1
    return min(int(np.floor(a)), n - 1)


@numba.njit(cache=True, inline="always")
def _is_far(x, y, meta):  # pragma: no cover - compiled
    m = FAR * meta[3] / TOL
    return abs(x) > m or abs(y) > m


@numba.njit(cache=True, inline="always")
def slab_walk(ax, ay, bx, by, meta, dims):  # pragma: no cover - compiled
    """The grid's slab traversal of segment a-b (every kernel that walks a segment's cells uses it).

    Slabs are the grid columns along the segment's major axis u (x if |dx| >= |dy|, else y), the
    minor axis v. Returns (walk, c0, c1): the slabs c0..c1 (those within tol of the segment's u
    range) and `walk`, the parameters `slab_rows` reads: (xmajor, au, av, du, dv, ulo, uhi, uo, vo,
    nv, h, tol, 1 / h). ``walk[3] >= 0`` (du) says that slab c0 is at a's end.
    """
    x0, y0, h, tol = meta[0], meta[1], meta[2], meta[3]
    nx, ny = dims[0], dims[1]
    xmajor = abs(bx - ax) >= abs(by - ay)
    if xmajor:
        au, av, bu, bv, uo, vo, nu, nv = ax, ay, bx, by, x0, y0, nx, ny
    else:
        au, av, bu, bv, uo, vo, nu, nv = ay, ax, by, bx, y0, x0, ny, nx
    ulo, uhi = min(au, bu), max(au, bu)
    c0, c1 = _cell_range(ulo - tol, uhi + tol, uo, h, nu)
    return (xmajor, au, av, bu - au, bv - av, ulo, uhi, uo, vo, nv, h, tol, 1.0 / h), c0, c1


@numba.njit(cache=True, inline="always")
def slab_rows(walk, c):  # pragma: no cover - compiled
    """Rows r0..r1 (minor-axis cells) of slab c within tol of the segment: the minor coordinate's
    range over the slab's window widened by tol (parameters clipped to [0, 1]), widened by tol
    again; at most 3 rows. Cell id: ``r * nx + c`` if walk[0] (x major), else ``c * nx + r``."""
    xmajor, au, av, du, dv, ulo, uhi, uo, vo, nv, h, tol, inv_h = walk
    w0 = max(uo + c * h - tol, ulo)
    w1 = min(uo + (c + 1) * h + tol, uhi)
    if du != 0.0:
        ta = min(max((w0 - au) / du, 0.0), 1.0)
        tb = min(max((w1 - au) / du, 0.0), 1.0)
    else:
        ta, tb = 0.0, 1.0
    va, vb = av + ta * dv, av + tb * dv
    return _rows_mul(va, vb, tol, vo, inv_h, nv)


@numba.njit(cache=True)
def segment_cells(ax, ay, bx, by, meta, dims, out):  # pragma: no cover - compiled
    """Writes into `out` the cells within tol of segment a-b (`slab_walk`, `slab_rows`); returns
    how many (`out` needs 3 (nx + ny) + 8 entries)."""
    walk, c0, c1 = slab_walk(ax, ay, bx, by, meta, dims)
    nx = dims[0]
    m = 0
    for c in range(c0, c1 + 1):
        r0, r1 = slab_rows(walk, c)
        for r in range(r0, r1 + 1):
            out[m] = r * nx + c if walk[0] else c * nx + r
            m += 1
    return m


# ---------------------------------------------------------------- range scans

@numba.njit(cache=True, inline="always")
def _ray_pair(e, r, ox, oy, table, best):  # pragma: no cover - compiled
    """The brute force's per-pair step: the smaller of best and ray r's hit on segment e."""
    c = table[e, r]
    t = c[0] + c[1] * ox + c[2] * oy
    u = c[3] + c[4] * ox + c[5] * oy
    if t >= 0.0 and u >= 0.0 and u <= 1.0 and t < best:
        return t
    return best


@numba.njit(cache=True)
def scan_brute_one(ox, oy, table, max_range, best):  # pragma: no cover - compiled
    """best[r]: distance from (ox, oy) along ray r to the first segment (all of them), at most
    max_range. `table` (E, R, 6): (t0, ta, tb, u0, ua, ub) of `visibility.ray_coefficients`,
    t = t0 + ta x + tb y and u = u0 + ua x + ub y, evaluated left to right."""
    n_seg, n_rays = table.shape[0], table.shape[1]
    for r in range(n_rays):
        best[r] = np.inf
    for e in range(n_seg):
        for r in range(n_rays):
            best[r] = _ray_pair(e, r, ox, oy, table, best[r])
    for r in range(n_rays):
        best[r] = min(best[r], max_range)


@numba.njit(cache=True)
def scan_grid_one(ox, oy, dirs, table, grid, max_range, best):  # pragma: no cover - compiled
    """`scan_brute_one` through the segment grid: each ray walks the slabs of its major axis from
    the origin and stops after the slab in which its best hit lies at least tol before the slab's
    far side. Exact: an unvisited segment's exact hit lies beyond that side, so its computed t
    (within 1.1e-9 M < tol of the exact one, and found in a visited cell whenever its exact hit
    is) exceeds the best; the per-pair arithmetic is the brute force's, so the minimum is too.
    Slab bounds and rows use reciprocals (1 / h, 1 / du): their last-bit errors sit far below
    the tol by which every range is widened."""
    meta, dims, start, items = grid
    if _is_far(ox, oy, meta):
        scan_brute_one(ox, oy, table, max_range, best)
        return
    x0, y0, h, tol = meta[0], meta[1], meta[2], meta[3]
    nx, ny = dims[0], dims[1]
    inv_h = 1.0 / h
    for r in range(len(dirs)):
        dx, dy = dirs[r, 0], dirs[r, 1]
        xmajor = abs(dx) >= abs(dy)
        if xmajor:
            ou, ov, du, dv, uo, vo, nu, nv = ox, oy, dx, dy, x0, y0, nx, ny
        else:
            ou, ov, du, dv, uo, vo, nu, nv = oy, ox, dy, dx, y0, x0, ny, nx
        inv_du = 1.0 / du
        b = np.inf
        step = 1 if du > 0.0 else -1
        a = (ou - uo) * inv_h
        if a < 0.0:
            c = 0 if step > 0 else -1
        elif a >= nu:
            c = nu - 1 if step < 0 else nu
        else:
            c = min(int(np.floor(a)), nu - 1)
        while 0 <= c < nu:
            lo_u = uo + c * h
            hi_u = lo_u + h
            t_lo, t_hi = (lo_u - tol - ou) * inv_du, (hi_u + tol - ou) * inv_du
            if t_lo > t_hi:
                t_lo, t_hi = t_hi, t_lo
            t_lo = max(t_lo, 0.0)
            if t_lo > max_range + tol:
                break  # nothing nearer than the range is left
            r0, r1 = _rows_mul(ov + t_lo * dv, ov + t_hi * dv, tol, vo, inv_h, nv)
            for rr in range(r0, r1 + 1):
                cell = rr * nx + c if xmajor else c * nx + rr
                for s in range(start[cell], start[cell + 1]):
                    b = _ray_pair(items[s], r, ox, oy, table, b)
            if b <= ((hi_u if step > 0 else lo_u) - ou) * inv_du - tol:
                break
            c += step
        best[r] = min(b, max_range)


@numba.njit(cache=True)
def scan_grid(origins, dirs, table, grid, max_range, out):  # pragma: no cover - compiled
    """out[i]: `scan_grid_one` of origins[i] (N, 2)."""
    for i in range(len(origins)):
        scan_grid_one(origins[i, 0], origins[i, 1], dirs, table, grid, max_range, out[i])


# ---------------------------------------------------------------- nearest corners

@numba.njit(cache=True, inline="always")
def _insert(d2, k, top_d, top_i, count, need):  # pragma: no cover - compiled
    """Insert (d2, k) into the (d2, index)-sorted top list; returns the new count."""
    if count == need:
        if d2 > top_d[need - 1] or (d2 == top_d[need - 1] and k > top_i[need - 1]):
            return count
        pos = need - 1
    else:
        pos = count
        count += 1
    while pos > 0 and (top_d[pos - 1] > d2 or (top_d[pos - 1] == d2 and top_i[pos - 1] > k)):
        top_d[pos] = top_d[pos - 1]
        top_i[pos] = top_i[pos - 1]
        pos -= 1
    top_d[pos] = d2
    top_i[pos] = k
    return count


@numba.njit(cache=True)
def nearest_brute(px, py, pts, need, top_d, top_i):  # pragma: no cover - compiled
    """top_i[:need]: the `need` points nearest to (px, py), by d2 = rx rx + ry ry (r = point - p),
    equal d2 in index order (numpy's stable argsort of d2)."""
    count = 0
    for k in range(len(pts)):
        rx, ry = pts[k, 0] - px, pts[k, 1] - py
        count = _insert(rx * rx + ry * ry, k, top_d, top_i, count, need)


@numba.njit(cache=True)
def nearest_grid(px, py, pts, grid, need, top_d, top_i):  # pragma: no cover - compiled
    """`nearest_brute` by rings of cells around p's cell (clamped into the grid). Stops when the
    need-th d2 is below (rho - tol)^2, rho the distance from p to the visited square's sides
    inside the grid: every unvisited point lies beyond rho, so its d2 is larger (no tie), and
    the list is the brute force's."""
    meta, dims, start, items = grid
    if _is_far(px, py, meta):
        nearest_brute(px, py, pts, need, top_d, top_i)
        return
    x0, y0, h, tol = meta[0], meta[1], meta[2], meta[3]
    nx, ny = dims[0], dims[1]
    ci = min(max(int(np.floor(min(max((px - x0) / h, -1.0), nx + 1.0))), 0), nx - 1)
    cj = min(max(int(np.floor(min(max((py - y0) / h, -1.0), ny + 1.0))), 0), ny - 1)
    count = 0
    ring = 0
    while True:
        for j in range(cj - ring, cj + ring + 1):
            if j < 0 or j >= ny:
                continue
            edge_row = j == cj - ring or j == cj + ring
            i = ci - ring
            while i <= ci + ring:
                if 0 <= i < nx:
                    cell = j * nx + i
                    for s in range(start[cell], start[cell + 1]):
                        k = items[s]
                        rx, ry = pts[k, 0] - px, pts[k, 1] - py
                        count = _insert(rx * rx + ry * ry, k, top_d, top_i, count, need)
                i = i + 1 if edge_row or ring == 0 else i + 2 * ring
        rho = np.inf
        if ci - ring > 0:
            rho = min(rho, px - (x0 + (ci - ring) * h))
        if ci + ring + 1 < nx:
            rho = min(rho, x0 + (ci + ring + 1) * h - px)
        if cj - ring > 0:
            rho = min(rho, py - (y0 + (cj - ring) * h))
        if cj + ring + 1 < ny:
            rho = min(rho, y0 + (cj + ring + 1) * h - py)
        if rho == np.inf:
            return  # the square holds the whole grid
        if count == need and rho > tol and top_d[need - 1] < (rho - tol) * (rho - tol):
            return
        ring += 1


@numba.njit(cache=True)
def nearest_grid_many(points, pts, grid, need, out):  # pragma: no cover - compiled
    """out[i, :need]: `nearest_grid` of points[i] (N, 2) among `pts`."""
    top_d = np.empty(max(need, 1))
    for i in range(len(points)):
        nearest_grid(points[i, 0], points[i, 1], pts, grid, need, top_d, out[i])


# ---------------------------------------------------------------- broad phase

@numba.njit(cache=True)
def boxes_meeting(lx, ly, hx, hy, bbs, grid, stamp, qid, out):  # pragma: no cover - compiled
    """Writes into `out`, ascending, the boxes bbs[k] (xmin, ymin, xmax, ymax) that meet the
    closed box [lx, hx] x [ly, hy]; returns how many. The brute force's test on the items of the
    cells the box meets (a box meeting it shares a point, whose cell both registered: floored
    indices are monotone); `stamp` (one int per box) and the fresh `qid` skip repeats."""
    meta, dims, start, items = grid
    x0, y0, h = meta[0], meta[1], meta[2]
    nx, ny = dims[0], dims[1]
    i0, i1 = _cell_range(lx, hx, x0, h, nx)
    j0, j1 = _cell_range(ly, hy, y0, h, ny)
    m = 0
    for j in range(j0, j1 + 1):
        for i in range(i0, i1 + 1):
            cell = j * nx + i
            for s in range(start[cell], start[cell + 1]):
                k = items[s]
                if stamp[k] == qid:
                    continue
                stamp[k] = qid
                if bbs[k, 0] <= hx and lx <= bbs[k, 2] and bbs[k, 1] <= hy and ly <= bbs[k, 3]:
                    out[m] = k
                    m += 1
    for s in range(1, m):  # insertion sort: m is small
        k = out[s]
        t = s
        while t > 0 and out[t - 1] > k:
            out[t] = out[t - 1]
            t -= 1
        out[t] = k
    return m
