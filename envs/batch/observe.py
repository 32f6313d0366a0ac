"""Batched observations: the scalar `vistrack.envs.observation.Observer`'s vectors for B worlds.

Frame, normalisation and layout are the Observer's (see `vistrack.envs.tracking`); this module
takes its precomputed constants (centre, scale, speed bounds, the others' order, the corner list)
and applies the same array operations with a leading world axis, so every entry but the range
scan is bit-identical to the scalar env's. The range scan runs in a compiled kernel: the same
ray-segment formulas as `vistrack.envs.visibility.RayCaster`, evaluated without BLAS (whose
fused multiply-adds the scalar product may use), so it agrees to float32 rounding.

A torch or JAX port: everything here is already array-shaped except the scan, which would be
the RayCaster's (2 E R, 2) @ (2, N) product chunked over worlds to bound its memory.
"""

from __future__ import annotations

import numba
import numpy as np

from vistrack.envs.observation import Observer
from vistrack.envs.visibility import ray_directions


@numba.njit(cache=True)
def scan(origins, t0, ta, tb, u0, ua, ub, max_range, out):  # pragma: no cover - compiled
    """out[i, r]: distance from origins[i] along ray r to the first segment (coefficients
    (E, R) as in RayCaster: t = t0 + ta x + tb y, u = u0 + ua x + ub y), at most max_range."""
    n_seg, n_rays = t0.shape
    best = np.empty(n_rays)
    for i in range(len(origins)):
        ox, oy = origins[i, 0], origins[i, 1]
        best[:] = np.inf
        for e in range(n_seg):
            for r in range(n_rays):
                t = t0[e, r] + ta[e, r] * ox + tb[e, r] * oy
                u = u0[e, r] + ua[e, r] * ox + ub[e, r] * oy
                if t >= 0.0 and u >= 0.0 and u <= 1.0 and t < best[r]:
                    best[r] = t
        for r in range(n_rays):
            out[i, r] = min(best[r], max_range)


@numba.njit(cache=True)
def observe_kernel(pos, vel, los, elapsed, inv, centre_n, inv_speed, others, o_rays, o_corners,
                   t0, ta, tb, u0, ua, ub, corners_n, corner_cols, is_open, low, high, out):  # pragma: no cover
    """Writes every observation (B, A, D) into `out` (float32): the Observer's formulas per
    entry; the K nearest corners by a stable selection (ties: lower corner index first)."""
    b_count, a_count = pos.shape[0], pos.shape[1]
    n_corners = len(corner_cols)
    row = np.empty(out.shape[2])
    rays = np.empty(max(t0.shape[1], 1))
    n_c = len(corners_n)
    d2 = np.empty(max(n_c, 1))
    taken = np.zeros(max(n_c, 1), dtype=np.bool_)
    order = np.empty(max(n_c, 1), dtype=np.int64)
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
            if t0.shape[1] > 0:
                _scan_one(px, py, t0, ta, tb, u0, ua, ub, 1.0, rays)
                for r in range(t0.shape[1]):
                    row[o_rays + r] = rays[r]
            if n_corners > 0:
                if n_c == 0:
                    for c in range(2 * n_corners):
                        row[o_corners + c] = 0.0
                else:
                    for c in range(n_c):
                        rx, ry = corners_n[c, 0] - px, corners_n[c, 1] - py
                        d2[c] = rx * rx + ry * ry
                        taken[c] = False
                    need = min(corner_cols[n_corners - 1] + 1, n_c)
                    for s in range(need):  # stable selection of the nearest `need` corners
                        best = -1
                        for c in range(n_c):
                            if not taken[c] and (best < 0 or d2[c] < d2[best]):
                                best = c
                        taken[best] = True
                        order[s] = best
                    for k in range(n_corners):
                        c = order[corner_cols[k]]
                        row[o_corners + 2 * k] = corners_n[c, 0] - px
                        row[o_corners + 2 * k + 1] = corners_n[c, 1] - py
            for d in range(len(row)):
                v = row[d]
                if is_open:
                    v = min(max(v, low[d]), high[d])
                out[w, i, d] = v


@numba.njit(cache=True)
def _scan_one(ox, oy, t0, ta, tb, u0, ua, ub, max_range, best):  # pragma: no cover - compiled
    n_seg, n_rays = t0.shape
    best[:] = np.inf
    for e in range(n_seg):
        for r in range(n_rays):
            t = t0[e, r] + ta[e, r] * ox + tb[e, r] * oy
            u = u0[e, r] + ua[e, r] * ox + ub[e, r] * oy
            if t >= 0.0 and u >= 0.0 and u <= 1.0 and t < best[r]:
                best[r] = t
    for r in range(n_rays):
        best[r] = min(best[r], max_range)


class BatchObserver:
    """Every agent's observation in every world.

    Args:
        observer: the scalar env's `Observer` of the same map and config.
        tmap: the map (the scan's segments: obstacle edges and the bounds).
        box: the view box (xmin, ymin, xmax, ymax).
        n_rays: range-scan rays.
    """

    def __init__(self, observer: Observer, tmap, box: tuple[float, float, float, float],
                 n_rays: int) -> None:
        self.o = observer
        self.dim = len(observer.low)
        self.n_rays = n_rays
        if n_rays:
            x0, y0, x1, y1 = box
            polys = list(tmap.obstacles)
            if tmap.bounds is not None:
                polys.append(np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]]))
            inv = observer._inv
            p = np.concatenate(polys) * inv if polys else np.zeros((0, 2))
            q = np.concatenate([np.roll(x, -1, axis=0) for x in polys]) * inv if polys else np.zeros((0, 2))
            self._coef = ray_coefficients(ray_directions(n_rays), p, q)
        else:
            self._coef = tuple(np.zeros((0, 0)) for _ in range(6))
        o = observer
        self._consts = (o._inv, np.ascontiguousarray(o._centre_n), np.ascontiguousarray(o._inv_speed[:, 0]),
                        np.ascontiguousarray(o._others, dtype=np.int64), o.o_rays, o.o_corners,
                        *self._coef, np.ascontiguousarray(o._corners_n).reshape(-1, 2),
                        np.ascontiguousarray(o._corner_cols, dtype=np.int64), o.open,
                        o.low.astype(np.float64), o.high.astype(np.float64))

    def observe(self, pos: np.ndarray, vel: np.ndarray, los: np.ndarray,
                elapsed: np.ndarray) -> np.ndarray:
        """(B, A, D) float32 from positions and velocities (B, A, 2), LOS (B, A, A), elapsed (B,)
        (the compiled kernel)."""
        b_count, a_count = pos.shape[:2]
        out = np.empty((b_count, a_count, self.dim), dtype=np.float32)
        if b_count:
            observe_kernel(np.ascontiguousarray(pos), np.ascontiguousarray(vel), np.ascontiguousarray(los),
                           np.ascontiguousarray(elapsed, dtype=np.float64), *self._consts, out)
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
            scan(pn.reshape(-1, 2), *self._coef, 1.0, rays)
            obs[:, :, o.o_rays:o.o_corners] = rays.reshape(b_count, a_count, -1)
        if len(o._corner_cols):
            if len(o._corners_n):
                flat = pn.reshape(-1, 2)
                rel = o._corners_n[None, :, :] - flat[:, None, :]               # (N, C, 2)
                d2 = np.einsum("acx,acx->ac", rel, rel)
                order = np.argsort(d2, axis=1, kind="stable")[:, o._corner_cols]
                rows = np.arange(len(flat))[:, None]
                obs[:, :, o.o_corners:] = rel[rows, order].reshape(b_count, a_count, -1)
            else:
                obs[:, :, o.o_corners:] = 0.0
        if o.open:
            np.clip(obs, o.low, o.high, out=obs)
        return obs.astype(np.float32)


def ray_coefficients(directions: np.ndarray, p: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, ...]:
    """(t0, ta, tb, u0, ua, ub), each (E, R): ray o + t d meets segment p + u (q - p) at
    t = t0 + ta o_x + tb o_y, u = u0 + ua o_x + ub o_y (RayCaster's construction: a ray within
    1e-6 rad of parallel to a segment ignores it)."""
    d = np.asarray(directions, dtype=np.float64).reshape(-1, 2)
    ex, ey = (q[:, 0] - p[:, 0])[:, None], (q[:, 1] - p[:, 1])[:, None]
    dx, dy = d[None, :, 0], d[None, :, 1]
    den = dx * ey - dy * ex                                   # (E, R): cross(d, e)
    ok = np.abs(den) > 1e-6 * np.hypot(ex, ey)
    inv = np.zeros(den.shape)
    np.divide(1.0, den, out=inv, where=ok)
    px, py = p[:, 0:1], p[:, 1:2]
    t0 = np.where(ok, (px * ey - py * ex) * inv, np.inf)      # parallel: never the nearest
    u0 = np.where(ok, (px * dy - py * dx) * inv, 0.5)
    ta, tb = -ey * inv * ok, ex * inv * ok
    ua, ub = -dy * inv * ok, dx * inv * ok
    return tuple(np.ascontiguousarray(np.broadcast_to(c, den.shape)) for c in (t0, ta, tb, u0, ua, ub))
