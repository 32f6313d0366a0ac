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

    def observe(self, pos: np.ndarray, vel: np.ndarray, los: np.ndarray,
                elapsed: np.ndarray) -> np.ndarray:
        """(B, A, D) float32 from positions and velocities (B, A, 2), LOS (B, A, A), elapsed (B,)."""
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
                order = np.argsort(d2, axis=1)[:, o._corner_cols]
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
