"""Compiled map queries of the privileged policies on big maps, through the env's uniform grids.

The functions of `vistrack.policies.map_corners` (`vertices_visible`, `segments_clear`,
`edge_clearance`, `inside_obstacle`) are numpy over points x vertices x edges: on a map of 2,000
vertices one call builds (N, M, K) arrays of millions of entries (7.8 s and 0.6 GB for two points;
max-min-escape's 17 candidates took 3.7 GB). Where `MapCorners.indexed` is set (maps of
`vistrack.envs.spatial.INDEX_MIN_ITEMS` edges or more, or as `spatial.index_mode` says) they come
here instead, with the same answers:

* the edges are registered in a `spatial.segment_grid` (every cell within tol of an edge);
* a segment query (sight of a vertex, a straight move) tests the edges of the cells within tol of
  the segment with the brute force's own arithmetic (`_proper`: the four cross products of
  `map_corners._proper_crossings`, in its order), stopping at the first crossing. An edge that
  crosses the segment meets it, so it is registered in a cell the segment visits: the verdict is
  the brute force's;
* `edge_clearance` searches rings of cells around the point (as `grid_kernels.nearest_grid`)
  until the nearest distance found lies inside the visited square: the brute force's minimum;
* `inside_obstacle` runs the brute force's even-odd count on the polygons whose box, widened by
  tol, holds the point. Outside a polygon's widened box the count is even in floats too (every
  crossing counts, or none), so the parity is the brute force's.

Frame: world coordinates (m). Imported only where an index is in use (it loads numba); the
kernels compile once per machine and are cached.
"""

from __future__ import annotations

from typing import Any

import numba
import numpy as np

from vistrack.envs import spatial
from vistrack.envs.grid_kernels import _is_far, slab_rows, slab_walk

_EPS = 1e-12  # map_corners._EPS: the floor of |cd|^2 in the point-edge distance
BRUTE_EDGES = 128
"""Maps of at most this many edges answer `vertices_visible` by testing every edge in order
(compiled) rather than walking the grid's cells: 1,024 points, best of 5 on the 2-core machine,
brute / grid: pillars (19 edges) 0.34 / 1.18 ms, random 10 obstacles (65) 2.7 / 11.8 ms, 20 (124)
11.7 / 25.9 ms, 40 (246) 70 / 68 ms, 60 (381) 144 / 100 ms."""


@numba.njit(cache=True, inline="always")
def _proper(ax, ay, bx, by, cx, cy, dx, dy):  # pragma: no cover - compiled
    """Segment a-b properly crosses edge c-d: `map_corners._proper_crossings`'s arithmetic."""
    abx, aby = bx - ax, by - ay
    cdx, cdy = dx - cx, dy - cy
    o1 = abx * (cy - ay) - aby * (cx - ax)
    o2 = abx * (dy - ay) - aby * (dx - ax)
    o3 = cdx * (ay - cy) - cdy * (ax - cx)
    o4 = cdx * (by - cy) - cdy * (bx - cx)
    return o1 * o2 < 0 and o3 * o4 < 0


@numba.njit(cache=True, inline="always")
def _cell_crosses(c, ax, ay, bx, by, edges, start, items):  # pragma: no cover - compiled
    for s in range(start[c], start[c + 1]):
        e = items[s]
        if _proper(ax, ay, bx, by, edges[e, 0, 0], edges[e, 0, 1], edges[e, 1, 0], edges[e, 1, 1]):
            return True
    return False


@numba.njit(cache=True)
def _crosses(ax, ay, bx, by, edges, grid):  # pragma: no cover - compiled
    """Whether segment a-b properly crosses some edge. Candidates: the cells within tol of the
    segment, exactly those of `grid_kernels.segment_cells` (its slab walk, `slab_walk` and
    `slab_rows`), walked slab by slab from a's end (blockers of a vertex's sight tend to lie near
    the point), stopping at the first crossing."""
    meta, dims, start, items = grid
    if _is_far(ax, ay, meta) or _is_far(bx, by, meta):
        for e in range(len(edges)):
            if _proper(ax, ay, bx, by, edges[e, 0, 0], edges[e, 0, 1], edges[e, 1, 0], edges[e, 1, 1]):
                return True
        return False
    walk, c0, c1 = slab_walk(ax, ay, bx, by, meta, dims)
    nx = dims[0]
    for k in range(c1 - c0 + 1):
        c = c0 + k if walk[3] >= 0.0 else c1 - k  # du >= 0: slab c0 is at a's end
        r0, r1 = slab_rows(walk, c)
        for r in range(r0, r1 + 1):
            if _cell_crosses(r * nx + c if walk[0] else c * nx + r, ax, ay, bx, by, edges, start, items):
                return True
    return False


@numba.njit(cache=True, inline="always")
def _in_own_corner(px, py, verts, prev, nxt, m):  # pragma: no cover - compiled
    """Whether point (px, py) lies strictly inside vertex m's own (obstacle) corner."""
    vx, vy = verts[m, 0], verts[m, 1]
    dx, dy = px - vx, py - vy
    ux, uy = nxt[m, 0] - vx, nxt[m, 1] - vy
    wx, wy = vx - prev[m, 0], vy - prev[m, 1]
    return ux * dy - uy * dx > 0 and wx * dy - wy * dx > 0


@numba.njit(cache=True)
def _vertices_visible(points, verts, prev, nxt, edges, grid, out):  # pragma: no cover - compiled
    """out[n, m]: `map_corners.vertices_visible` (not inside the vertex's own corner, no crossing)."""
    for n in range(len(points)):
        px, py = points[n, 0], points[n, 1]
        for m in range(len(verts)):
            if _in_own_corner(px, py, verts, prev, nxt, m):
                out[n, m] = False
            else:
                out[n, m] = not _crosses(px, py, verts[m, 0], verts[m, 1], edges, grid)


@numba.njit(cache=True)
def _vertices_visible_brute(points, verts, prev, nxt, edges, out):  # pragma: no cover - compiled
    """`_vertices_visible` testing every edge in order (few edges: cheaper than walking the grid's
    cells); the brute force's arithmetic and answers."""
    for n in range(len(points)):
        px, py = points[n, 0], points[n, 1]
        for m in range(len(verts)):
            vx, vy = verts[m, 0], verts[m, 1]
            seen = not _in_own_corner(px, py, verts, prev, nxt, m)
            if seen:
                for e in range(len(edges)):
                    if _proper(px, py, vx, vy, edges[e, 0, 0], edges[e, 0, 1], edges[e, 1, 0], edges[e, 1, 1]):
                        seen = False
                        break
            out[n, m] = seen


@numba.njit(cache=True)
def _segments_clear(a, b, edges, grid, out):  # pragma: no cover - compiled
    for n in range(len(a)):
        out[n] = not _crosses(a[n, 0], a[n, 1], b[n, 0], b[n, 1], edges, grid)


@numba.njit(cache=True, inline="always")
def _point_edge(px, py, edges, e):  # pragma: no cover - compiled
    """Distance from p to edge e: `map_corners.edge_clearance`'s arithmetic."""
    cx, cy = edges[e, 0, 0], edges[e, 0, 1]
    cdx, cdy = edges[e, 1, 0] - cx, edges[e, 1, 1] - cy
    t = ((px - cx) * cdx + (py - cy) * cdy) / max(cdx * cdx + cdy * cdy, _EPS)
    t = min(max(t, 0.0), 1.0)
    return np.hypot(px - (cx + t * cdx), py - (cy + t * cdy))


@numba.njit(cache=True)
def _clearance_one(px, py, edges, grid):  # pragma: no cover - compiled
    meta, dims, start, items = grid
    best = np.inf
    if _is_far(px, py, meta):
        for e in range(len(edges)):
            best = min(best, _point_edge(px, py, edges, e))
        return best
    x0, y0, h, tol = meta[0], meta[1], meta[2], meta[3]
    nx, ny = dims[0], dims[1]
    ci = min(max(int(np.floor(min(max((px - x0) / h, -1.0), nx + 1.0))), 0), nx - 1)
    cj = min(max(int(np.floor(min(max((py - y0) / h, -1.0), ny + 1.0))), 0), ny - 1)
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
                        best = min(best, _point_edge(px, py, edges, items[s]))
                i = i + 1 if edge_row or ring == 0 else i + 2 * ring
        rho = np.inf  # distance from p to the visited square's sides inside the grid
        if ci - ring > 0:
            rho = min(rho, px - (x0 + (ci - ring) * h))
        if ci + ring + 1 < nx:
            rho = min(rho, x0 + (ci + ring + 1) * h - px)
        if cj - ring > 0:
            rho = min(rho, py - (y0 + (cj - ring) * h))
        if cj + ring + 1 < ny:
            rho = min(rho, y0 + (cj + ring + 1) * h - py)
        if rho == np.inf or (rho > tol and best < rho - tol):
            return best  # an unvisited edge's nearest point lies beyond rho - tol
        ring += 1


@numba.njit(cache=True)
def _edge_clearance(points, edges, grid, out):  # pragma: no cover - compiled
    for n in range(len(points)):
        out[n] = _clearance_one(points[n, 0], points[n, 1], edges, grid)


@numba.njit(cache=True)
def _inside_obstacle(points, edges, edge_starts, plo, phi, tol, out):  # pragma: no cover - compiled
    n_poly = len(edge_starts)
    for n in range(len(points)):
        x, y = points[n, 0], points[n, 1]
        out[n] = False
        for k in range(n_poly):
            if not (plo[k, 0] - tol <= x <= phi[k, 0] + tol and plo[k, 1] - tol <= y <= phi[k, 1] + tol):
                continue
            e1 = edge_starts[k + 1] if k + 1 < n_poly else len(edges)
            hits = 0
            for e in range(edge_starts[k], e1):
                ax, ay, bx, by = edges[e, 0, 0], edges[e, 0, 1], edges[e, 1, 0], edges[e, 1, 1]
                if (ay > y) != (by > y):
                    if x < ax + (y - ay) * (bx - ax) / (by - ay):
                        hits += 1
            if hits % 2 == 1:
                out[n] = True
                break


@numba.njit(cache=True)
def _shadow_distances(cands, e, verts, prev, nxt, edges, grid, out):  # pragma: no cover - compiled
    """out[c]: `pursuers.shadow_escape_times` times v_e: the least distance from e to the shadow
    ray of a convex vertex seen from cands[c] and tangent to its polygon (inf: none; 0: e unseen).

    The brute force's per-vertex arithmetic, but the sight of a vertex (the costly part) is tested
    only for tangent vertices, nearest first, until one is seen: its distance is the minimum."""
    m = len(verts)
    dist = np.empty(m)
    for c in range(len(cands)):
        px, py = cands[c, 0], cands[c, 1]
        if _crosses(px, py, e[0], e[1], edges, grid):
            out[c] = 0.0
            continue
        for k in range(m):
            vx, vy = verts[k, 0], verts[k, 1]
            rx, ry = vx - px, vy - py
            side_prev = rx * (prev[k, 1] - vy) - ry * (prev[k, 0] - vx)
            side_next = rx * (nxt[k, 1] - vy) - ry * (nxt[k, 0] - vx)
            if not side_prev * side_next >= 0:
                dist[k] = np.inf
                continue
            n2 = max(rx * rx + ry * ry, 1e-300)
            t = max((rx * (e[0] - vx) + ry * (e[1] - vy)) / n2, 0.0)
            dist[k] = np.hypot(e[0] - (vx + t * rx), e[1] - (vy + t * ry))
        order = np.argsort(dist)
        out[c] = np.inf
        for j in range(m):
            k = order[j]
            if dist[k] == np.inf:
                break
            vx, vy = verts[k, 0], verts[k, 1]
            dx, dy = px - vx, py - vy
            ux, uy = nxt[k, 0] - vx, nxt[k, 1] - vy
            wx, wy = vx - prev[k, 0], vy - prev[k, 1]
            if ux * dy - uy * dx > 0 and wx * dy - wy * dx > 0:
                continue  # the vertex's own corner hides it
            if not _crosses(px, py, vx, vy, edges, grid):
                out[c] = dist[k]
                break


def _kernel_arg(x: np.ndarray) -> np.ndarray:
    """A query's points as the compiled kernels take them: float64, C-contiguous and writeable.

    numba compiles (and loads from its cache, ~3 ms per process) one specialization per layout and
    read-only flag: a read-only or broadcast argument would meet a second one on its first use
    (a big map's first `waypoints` step paid it), so every query argument has the same type."""
    return np.require(x, dtype=np.float64, requirements=("C", "W"))


class MapIndex:
    """The grids of one `MapCorners` and the compiled queries over them (see the module docstring)."""

    def __init__(self, mc: Any) -> None:  # a `map_corners.MapCorners` (not imported: it imports this)
        self.edges = np.ascontiguousarray(mc.edges, dtype=np.float64)
        self.grid = spatial.segment_grid(self.edges[:, 0], self.edges[:, 1]).arrays
        self.edge_starts = np.ascontiguousarray(mc.edge_starts, dtype=np.int64)
        self.plo = np.array([p.min(axis=0) for p in mc.polygons]).reshape(-1, 2)
        self.phi = np.array([p.max(axis=0) for p in mc.polygons]).reshape(-1, 2)
        self.tol = spatial.TOL * max(1.0, float(np.abs(self.edges).max()) if len(self.edges) else 1.0)
        self._mc = (mc.vertices, mc.prev, mc.next)

    @property
    def nbytes(self) -> int:
        return int(sum(a.nbytes for a in self.grid) + self.plo.nbytes + self.phi.nbytes)

    def vertices_visible(self, points: np.ndarray) -> np.ndarray:
        verts, prev, nxt = self._mc
        out = np.empty((len(points), len(verts)), dtype=bool)
        pts = _kernel_arg(points)
        if len(self.edges) <= BRUTE_EDGES:
            _vertices_visible_brute(pts, verts, prev, nxt, self.edges, out)
        else:
            _vertices_visible(pts, verts, prev, nxt, self.edges, self.grid, out)
        return out

    def shadow_distances(self, cands: np.ndarray, e: np.ndarray) -> np.ndarray:
        """(C,) `_shadow_distances` of candidate pursuer positions (C, 2) against evader e (2,)."""
        verts, prev, nxt = self._mc
        out = np.empty(len(cands))
        _shadow_distances(_kernel_arg(cands), _kernel_arg(e),
                          verts, prev, nxt, self.edges, self.grid, out)
        return out

    def segments_clear(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        shape = np.broadcast_shapes(a.shape, b.shape)
        aa = _kernel_arg(np.broadcast_to(a, shape).reshape(-1, 2))
        bb = _kernel_arg(np.broadcast_to(b, shape).reshape(-1, 2))
        out = np.empty(len(aa), dtype=bool)
        _segments_clear(aa, bb, self.edges, self.grid, out)
        return out.reshape(shape[:-1])

    def edge_clearance(self, points: np.ndarray) -> np.ndarray:
        out = np.empty(len(points))
        _edge_clearance(_kernel_arg(points), self.edges, self.grid, out)
        return out

    def inside_obstacle(self, points: np.ndarray) -> np.ndarray:
        out = np.empty(len(points), dtype=bool)
        _inside_obstacle(_kernel_arg(points), self.edges, self.edge_starts,
                         self.plo, self.phi, self.tol, out)
        return out
