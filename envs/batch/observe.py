"""Batched observations: the scalar `vistrack.envs.observation.Observer`'s vectors for B worlds.

Frame, normalisation and layout are the Observer's (see `vistrack.envs.tracking`); this module
takes its precomputed constants (centre, scale, speed bounds, the others' order, the corner list,
the scan's coefficient tables) and applies the same operations with a leading world axis, so every
entry is bit-identical to the scalar env's: the range scan evaluates each (ray, segment) pair as
`vistrack.envs.rays.RayCaster` does (the same float64 operations, no BLAS), and the nearest
corners are ranked by the same squared distances, equidistant ones in index order.

Spatial index (maps of `BATCH_INDEX_MIN` segments or corners or more, or as
`vistrack.envs.spatial.index_mode` says): rays walk the grid cells of the segments and stop at the
first hit, corners come from a ring search (`vistrack.envs.grid_kernels`, the scalar env's
kernels); below, every pair is evaluated. Both give the same values.

A torch or JAX port: everything here is already array-shaped except the scan and the corner
ranking, which would be the brute force's (N, E, R) pair evaluation chunked over worlds (or a
fixed number of grid steps per ray with masks) and a top-k of the (N, C) squared distances.
"""

from __future__ import annotations

import numba
import numpy as np

from vistrack.envs import spatial
from vistrack.envs.batch.kernel import kernel
from vistrack.envs.grid_kernels import _insert, nearest_grid, scan_brute_one, scan_grid_one
from vistrack.envs.observation import Observer
from vistrack.envs.rays import ray_coefficients  # noqa: F401  (re-exported: its former home)

BATCH_INDEX_MIN = 48  # segments (or corners) from which the batch's observations use the index (measured)


@numba.njit(cache=True)
def scan(origins, table, max_range, out):  # pragma: no cover - compiled
    """out[i, r]: distance from origins[i] along ray r to the first segment (the (E, R, 6)
    coefficient table of RayCaster), at most max_range; every pair evaluated (the brute force of
    `grid_kernels`, the reference of the batch's `scan_soa`)."""
    for i in range(len(origins)):
        scan_brute_one(origins[i, 0], origins[i, 1], table, max_range, out[i])


@numba.njit(cache=True, inline="always")
def scan_soa_one(ox, oy, soa, max_range, best):  # pragma: no cover - compiled
    """`grid_kernels.scan_brute_one` on the table laid out (E, 6, R) (`soa_table`): the same
    per-pair arithmetic (t = t0 + ta x + tb y, u alike, left to right) and the same segment order
    per ray, so the same distances bit for bit; the inner loop runs over rays, which the compiler
    turns into vector instructions."""
    n_seg, n_rays = soa.shape[0], soa.shape[2]
    for r in range(n_rays):
        best[r] = np.inf
    for e in range(n_seg):
        for r in range(n_rays):
            t = soa[e, 0, r] + soa[e, 1, r] * ox + soa[e, 2, r] * oy
            u = soa[e, 3, r] + soa[e, 4, r] * ox + soa[e, 5, r] * oy
            b = best[r]
            best[r] = t if (t >= 0.0) & (u >= 0.0) & (u <= 1.0) & (t < b) else b
    for r in range(n_rays):
        best[r] = min(best[r], max_range)


@kernel
def scan_soa(origins, soa, max_range, out):  # pragma: no cover - compiled
    """out[i, r]: `scan_soa_one` of origins[i] (the batch's scan; `scan` is its reference)."""
    for i in range(len(origins)):
        scan_soa_one(origins[i, 0], origins[i, 1], soa, max_range, out[i])


def soa_table(table: np.ndarray) -> np.ndarray:
    """The (E, R, 6) coefficient table of `RayCaster` as (E, 6, R) (`scan_soa_one`'s layout)."""
    return np.ascontiguousarray(np.asarray(table, dtype=np.float64).transpose(0, 2, 1))


@numba.njit(cache=True, inline="always")
def _nearest(px, py, pts, need, top_d, top_i):  # pragma: no cover - compiled
    """`grid_kernels.nearest_brute`, inlined (the same insertion by (d2, index))."""
    count = 0
    for k in range(len(pts)):
        rx, ry = pts[k, 0] - px, pts[k, 1] - py
        count = _insert(rx * rx + ry * ry, k, top_d, top_i, count, need)


@kernel
def observe_kernel(pos, vel, los, elapsed, inv, centre_n, inv_speed, others, o_rays, o_corners,
                   dirs, table, soa, ray_index, ray_grid, corners_n, corner_cols,
                   corner_index, corner_grid, is_open, low, high, row, rays, top_d, order,
                   out):  # pragma: no cover
    """Writes every observation (B, A, D) into `out` (float32): the Observer's formulas per
    entry; the K nearest corners by (squared distance, index). `row` (D,), `rays` (max(R, 1),),
    `top_d`, `order` (max(K, 1),) are scratch: compiled without numba's reference counting (it
    allocates nothing)."""
    b_count, a_count = pos.shape[0], pos.shape[1]
    n_corners = len(corner_cols)
    n_rays = soa.shape[2]
    n_c = len(corners_n)
    need = min(n_corners, n_c)
    dim = out.shape[2]
    for w in range(b_count):
        for i in range(a_count):
            px, py = pos[w, i, 0] * inv, pos[w, i, 1] * inv
            row[0] = px * 2.0 - centre_n[0]
            row[1] = py * 2.0 - centre_n[1]
            row[2] = vel[w, i, 0] * inv_speed[i]
            row[3] = vel[w, i, 1] * inv_speed[i]
            row[4] = elapsed[w]
            for k in range(a_count - 1):
                j = others[i, k]
                row[5 + 5 * k] = pos[w, j, 0] * inv - px
                row[6 + 5 * k] = pos[w, j, 1] * inv - py
                row[7 + 5 * k] = vel[w, j, 0] * inv_speed[j]
                row[8 + 5 * k] = vel[w, j, 1] * inv_speed[j]
                row[9 + 5 * k] = 1.0 if los[w, i, j] else 0.0
            if n_rays > 0:
                if ray_index:
                    scan_grid_one(px, py, dirs, table, ray_grid, 1.0, rays)
                else:
                    scan_soa_one(px, py, soa, 1.0, rays)
                for r in range(n_rays):
                    row[o_rays + r] = rays[r]
            if n_corners > 0:
                if n_c == 0:
                    for c in range(2 * n_corners):
                        row[o_corners + c] = 0.0
                else:
                    if corner_index:
                        nearest_grid(px, py, corners_n, corner_grid, need, top_d, order)
                    else:
                        _nearest(px, py, corners_n, need, top_d, order)
                    for k in range(n_corners):
                        c = order[corner_cols[k]]
                        row[o_corners + 2 * k] = corners_n[c, 0] - px
                        row[o_corners + 2 * k + 1] = corners_n[c, 1] - py
            for d in range(dim):
                v = row[d]
                if is_open:
                    v = min(max(v, low[d]), high[d])
                out[w, i, d] = v


class BatchObserver:
    """Every agent's observation in every world.

    Args:
        observer: the scalar env's `Observer` of the same map and config (its scan segments,
            obstacle edges and the bounds, coefficient tables and corner list are shared).
        n_rays: range-scan rays.
        index: use the spatial index (default: `spatial.use_index` with `BATCH_INDEX_MIN`).
    """

    def __init__(self, observer: Observer, n_rays: int, index: bool | None = None) -> None:
        self.o = observer
        self.dim = len(observer.low)
        self.n_rays = n_rays
        o = observer
        caster = o._rays
        if n_rays and caster is not None:
            self._table = caster.table
            dirs = caster.directions
            ray_index = (spatial.use_index(caster.n_segments, BATCH_INDEX_MIN) if index is None
                         else bool(index)) and caster.n_segments > 0
            ray_grid = caster.grid if caster.index or not ray_index else spatial.segment_grid(caster.p, caster.q)
        else:
            self._table = np.zeros((0, 0, 6))
            dirs, ray_index, ray_grid = np.zeros((0, 2)), False, spatial.empty_grid()
        self.soa = soa_table(self._table)
        n_c = len(o._corners_n)
        corner_index = (spatial.use_index(n_c, BATCH_INDEX_MIN) if index is None else bool(index)) and n_c > 0
        corner_grid = (o.corner_grid if o.corner_index or not corner_index else spatial.point_grid(o._corners_n))
        self.ray_index, self.corner_index = ray_index, corner_index
        self.grids = (ray_grid, corner_grid)
        self._consts = (o._inv, np.ascontiguousarray(o._centre_n), np.ascontiguousarray(o._inv_speed[:, 0]),
                        np.ascontiguousarray(o._others, dtype=np.int64), o.o_rays, o.o_corners,
                        np.ascontiguousarray(dirs), self._table, self.soa, ray_index, ray_grid.arrays,
                        np.ascontiguousarray(o._corners_n).reshape(-1, 2),
                        np.ascontiguousarray(o._corner_cols, dtype=np.int64), corner_index,
                        corner_grid.arrays, o.open, o.low.astype(np.float64), o.high.astype(np.float64))
        k = max(len(o._corner_cols), 1)
        self._scratch = (np.empty(self.dim), np.empty(max(n_rays, 1)), np.empty(k), np.empty(k, dtype=np.int64))

    def observe(self, pos: np.ndarray, vel: np.ndarray, los: np.ndarray,
                elapsed: np.ndarray) -> np.ndarray:
        """(B, A, D) float32 from positions and velocities (B, A, 2), LOS (B, A, A), elapsed (B,)
        (the compiled kernel)."""
        b_count, a_count = pos.shape[:2]
        out = np.empty((b_count, a_count, self.dim), dtype=np.float32)
        if b_count:
            observe_kernel(np.ascontiguousarray(pos), np.ascontiguousarray(vel), np.ascontiguousarray(los),
                           np.ascontiguousarray(elapsed, dtype=np.float64), *self._consts, *self._scratch, out)
        return out

    def observe_numpy(self, pos: np.ndarray, vel: np.ndarray, los: np.ndarray,
                      elapsed: np.ndarray) -> np.ndarray:
        """The same as `observe` in numpy array operations (the form a torch/JAX port follows;
        slower on the CPU, see scripts/bench_batch.py)."""
        o = self.o
        b_count, a_count = pos.shape[:2]
        pn = pos * o._inv
        obs = np.empty((b_count, a_count, self.dim), dtype=np.float64)
        obs[:, :, 0:2] = pn * 2.0 - o._centre_n
        own_vel = vel * o._inv_speed
        obs[:, :, 2:4] = own_vel
        obs[:, :, 4] = elapsed[:, None]
        others = o._others
        blk = obs[:, :, 5:o.o_rays].reshape(b_count, a_count, a_count - 1, 5)
        blk[:, :, :, 0:2] = pn[:, others] - pn[:, :, None, :]
        blk[:, :, :, 2:4] = own_vel[:, others]
        blk[:, :, :, 4] = los[:, o._rows, others]
        if self.n_rays:
            rays = np.empty((b_count * a_count, self.n_rays))
            scan(pn.reshape(-1, 2), self._table, 1.0, rays)
            obs[:, :, o.o_rays:o.o_corners] = rays.reshape(b_count, a_count, -1)
        if len(o._corner_cols):
            if len(o._corners_n):
                flat = pn.reshape(-1, 2)
                rel = o._corners_n[None, :, :] - flat[:, None, :]               # (N, C, 2)
                d2 = rel[:, :, 0] * rel[:, :, 0] + rel[:, :, 1] * rel[:, :, 1]
                order = np.argsort(d2, axis=1, kind="stable")[:, o._corner_cols]
                rows = np.arange(len(flat))[:, None]
                obs[:, :, o.o_corners:] = rel[rows, order].reshape(b_count, a_count, -1)
            else:
                obs[:, :, o.o_corners:] = 0.0
        if o.open:
            np.clip(obs, o.low, o.high, out=obs)
        return obs.astype(np.float32)

