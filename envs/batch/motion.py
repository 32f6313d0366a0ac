"""Batched motion kernels: collide-and-slide and free-space tests for N discs at once.

Frame and units as in `vistrack.envs.state`. Positions are flat (N, 2) float64 arrays (N = worlds
x agents, world-major); the geometry is a `vistrack.envs.contact.ContactGeometry` in its flat
array form. The algorithm is `vistrack.envs.world.World`'s, step for step, on the same compiled
contact primitives (`vistrack.envs.batch.jit`); only the broad phase differs: instead of
pymunk's tree, a uniform grid of the shapes' boxes (`vistrack.envs.grid_kernels.boxes_meeting`:
the boxes of the cells the query box meets), or on small maps a scan of every box; both apply
the same box test with the same pad to their candidates and list them ascending, so the
candidates are the same. The scalar world stays the reference; the differential tests compare
the two.

A torch or JAX port would run the `MAX_SLIDES` sweeps as a fixed loop over [N, shapes, features]
tensors with masks for rows that are done (every branch below becomes a `where`), at the cost of
evaluating every feature of every shape for every disc.
"""

from __future__ import annotations

import numba
import numpy as np

from vistrack.envs import spatial
from vistrack.envs.batch.jit import point_query, shape_segment_query
from vistrack.envs.batch.kernel import kernel
from vistrack.envs.grid_kernels import boxes_meeting
from vistrack.envs.world import MAX_SLIDES

BATCH_INDEX_MIN = 96  # shapes from which the broad phase uses the grid ("auto" mode; measured crossover)


@numba.njit(cache=True)
def near_shapes(x0, y0, x1, y1, reach, pad, bbs, out):  # pragma: no cover - compiled
    """Writes into `out` the indices, ascending, of shapes whose box meets the segment's box
    grown by reach + pad; returns how many."""
    g = reach + pad
    lx, ly = min(x0, x1) - g, min(y0, y1) - g
    hx, hy = max(x0, x1) + g, max(y0, y1) + g
    m = 0
    for k in range(len(bbs)):
        if bbs[k, 0] <= hx and lx <= bbs[k, 2] and bbs[k, 1] <= hy and ly <= bbs[k, 3]:
            out[m] = k
            m += 1
    return m


@numba.njit(cache=True)
def _near(x0, y0, x1, y1, reach, pad, bbs, broad, out):  # pragma: no cover - compiled
    """`near_shapes` through the grid when broad = (use_grid, grid, stamp, counter) says so."""
    use_grid, grid, stamp, counter = broad
    if not use_grid:
        return near_shapes(x0, y0, x1, y1, reach, pad, bbs, out)
    g = reach + pad
    counter[0] += 1
    return boxes_meeting(min(x0, x1) - g, min(y0, y1) - g, max(x0, x1) + g, max(y0, y1) + g, bbs,
                         grid, stamp, counter[0], out)


@numba.njit(cache=True)
def _is_free(x, y, near, m, geo, radius, free):  # pragma: no cover - compiled
    verts, normals, start, walls = geo
    if free[4] > 0.0 and not (free[0] <= x <= free[2] and free[1] <= y <= free[3]):
        return False
    for j in range(m):
        if point_query(verts, normals, start, walls, near[j], x, y)[0] < radius:
            return False
    return True


@numba.njit(cache=True)
def _away(x, y, reach, near, m, geo, bounds):  # pragma: no cover - compiled
    verts, normals, start, walls = geo
    best, nx, ny = reach, 0.0, 0.0
    found = False
    for j in range(m):
        dist, _, _, gx, gy = point_query(verts, normals, start, walls, near[j], x, y)
        if dist < best:
            best, nx, ny, found = dist, gx, gy, True
    if not found:
        best = np.inf
    if bounds[4] > 0.0:
        for dist, bx, by in ((x - bounds[0], 1.0, 0.0), (bounds[2] - x, -1.0, 0.0),
                             (y - bounds[1], 0.0, 1.0), (bounds[3] - y, 0.0, -1.0)):
            if dist < best:
                best, nx, ny = dist, bx, by
    return nx, ny


@numba.njit(cache=True)
def _slide(x, y, dx, dy, geo, bbs, radius, skin, pad, free, bounds, near, broad):  # pragma: no cover
    verts, normals, start, walls = geo
    sweep = radius + skin
    for _ in range(MAX_SLIDES):
        length = np.sqrt(dx * dx + dy * dy)
        if length <= 1e-12:
            break
        m = _near(x, y, x + dx, y + dy, sweep + skin, pad, bbs, broad, near)
        alpha, hx, hy = 1.0, 0.0, 0.0
        hit = False
        for j in range(m):
            a, nx, ny = shape_segment_query(verts, normals, start, walls, near[j], x, y, x + dx,
                                            y + dy, sweep)
            if a < alpha:
                alpha, hx, hy, hit = a, nx, ny, True
        if not hit:
            if _is_free(x + dx, y + dy, near, m, geo, radius, free):
                return x + dx, y + dy
            hx, hy = _away(x, y, sweep + skin, near, m, geo, bounds)
        else:
            travel = max(alpha * length - skin, 0.0) / length
            cx, cy = x + dx * travel, y + dy * travel
            if _is_free(cx, cy, near, m, geo, radius, free):
                x, y = cx, cy
            dx, dy = dx * (1.0 - alpha), dy * (1.0 - alpha)
        into = dx * hx + dy * hy
        if into < 0.0:
            dx, dy = dx - into * hx, dy - into * hy
        elif not hit:
            break
    return x, y


@kernel
def move(pos, cmd, dt, rows, geo, bbs, radius, skin, pad, free, bounds, vel, use_grid, grid, near, stamp,
         counter):  # pragma: no cover - compiled
    """Moves discs `rows` of `pos` (N, 2) in place by velocity commands `cmd` (N, 2) in m/s for
    `dt` s, sliding along the shapes; writes their realised velocities into `vel`. `near`,
    `stamp` (one int each per shape) and `counter` (1,) are the broad phase's scratch (compiled
    without numba's reference counting, which cost ~90% of the time: no allocation in here)."""
    broad = (use_grid, grid, stamp, counter)
    for i in rows:
        x0, y0 = pos[i, 0], pos[i, 1]
        x, y = _slide(x0, y0, cmd[i, 0] * dt, cmd[i, 1] * dt, geo, bbs, radius, skin, pad, free,
                      bounds, near, broad)
        pos[i, 0], pos[i, 1] = x, y
        vel[i, 0], vel[i, 1] = (x - x0) / dt, (y - y0) / dt


@kernel
def free_mask(pts, geo, bbs, radius, pad, free, use_grid, grid, near, stamp, counter,
              out):  # pragma: no cover - compiled
    """out[i]: whether a disc of `radius` at each point of `pts` (M, 2) overlaps nothing
    (scratch as for `move`)."""
    broad = (use_grid, grid, stamp, counter)
    for i in range(len(pts)):
        x, y = pts[i, 0], pts[i, 1]
        m = _near(x, y, x, y, radius, pad, bbs, broad, near)
        out[i] = _is_free(x, y, near, m, geo, radius, free)


class MotionKernel:
    """The world's geometry and constants packed for the kernels (one per batched env).

    Args:
        world: a scalar `vistrack.envs.world.World` of the same map, radius and dt (its skin,
            pad and free box are the batch's).
        index: broad phase through the grid (default: `spatial.use_index` of the shape count,
            with the threshold `BATCH_INDEX_MIN`).
    """

    def __init__(self, world, index: bool | None = None) -> None:
        geo = world.geometry
        self.geo = tuple(np.ascontiguousarray(a) for a in geo.arrays())
        self.bbs = np.ascontiguousarray(geo.bbs)
        self.index = (spatial.use_index(len(self.bbs), BATCH_INDEX_MIN) if index is None else bool(index)
                      ) and len(self.bbs) > 0
        self.grid = (spatial.box_grid(self.bbs[:, :2], self.bbs[:, 2:], per_cell=1.0) if self.index
                     else spatial.empty_grid())
        self.radius, self.skin, self.pad, self.dt = world.radius, world.skin, world.pad, world.dt
        # (xmin, ymin, xmax, ymax, flag): flag 0 for an open map
        f = world._free
        self.free = np.array([*f, 1.0] if f is not None else [0.0] * 5)
        b = world.map.bounds
        self.bounds = np.array([*b, 1.0] if b is not None else [0.0] * 5)
        # the kernels' scratch (they allocate nothing): candidate list, repeat stamps, query counter
        self._scratch = (np.empty(max(len(self.bbs), 1), dtype=np.int64),
                         np.zeros(max(len(self.bbs), 1), dtype=np.int64), np.zeros(1, dtype=np.int64))

    def move(self, pos: np.ndarray, cmd: np.ndarray, rows: np.ndarray, vel: np.ndarray) -> None:
        """In place: rows `rows` of `pos` (N, 2) move by `cmd` (N, 2) m/s; `vel` gets the
        realised velocities."""
        move(pos, cmd, self.dt, rows, self.geo, self.bbs, self.radius, self.skin, self.pad,
             self.free, self.bounds, vel, self.index, self.grid.arrays, *self._scratch)

    def free_mask(self, pts: np.ndarray) -> np.ndarray:
        """(M,) bool: which points (M, 2) are free for an agent disc."""
        pts = np.ascontiguousarray(pts, dtype=np.float64)
        out = np.empty(len(pts), dtype=np.bool_)
        free_mask(pts, self.geo, self.bbs, self.radius, self.pad, self.free, self.index, self.grid.arrays,
                  *self._scratch, out)
        return out
