"""Range scans: distances from origins along fixed directions to the first of fixed segments.

Frame: the caller's (the observation scans in map-size units, `vistrack.envs.observation`).
Every (ray, segment) pair is evaluated from precomputed coefficients as plain float64 operations
left to right (`RayCaster`), by the brute force over all pairs (numpy) and by the spatial index
(`vistrack.envs.grid_kernels.scan_grid_one`, compiled; rays walk the grid and stop at the first
hit), and by the batched env's kernels: all return the same distances, bit for bit.
"""

from __future__ import annotations

import numpy as np

from vistrack.envs import spatial


def ray_directions(n_rays: int) -> np.ndarray:
    """(n_rays, 2) unit vectors at angles 2 pi k / n_rays, k = 0 along +x."""
    ang = 2 * np.pi * np.arange(n_rays) / max(n_rays, 1)
    d = np.stack([np.cos(ang), np.sin(ang)], axis=1)
    d[np.abs(d) < 1e-12] = 0.0  # axis rays exactly on the axes (cos(pi/2) is 6e-17)
    return d


def ray_coefficients(directions: np.ndarray, p: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, ...]:
    """(t0, ta, tb, u0, ua, ub), each (E, R): ray o + t d meets segment p + u (q - p) at
    t = t0 + ta o_x + tb o_y, u = u0 + ua o_x + ub o_y (a ray within 1e-6 rad of parallel to a
    segment ignores it: t0 = inf there)."""
    d = np.asarray(directions, dtype=np.float64).reshape(-1, 2)
    p = np.asarray(p, dtype=np.float64).reshape(-1, 2)
    q = np.asarray(q, dtype=np.float64).reshape(-1, 2)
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


class RayCaster:
    """Range scans from any origins along fixed directions against fixed segments.

    For ray o + t d and segment p + u e, both t and u are affine in the origin o:
    t = (cross(p, e) - cross(o, e)) / den and u = (cross(p, d) - cross(o, d)) / den with
    den = cross(d, e). The coefficients of every (ray, segment) pair are precomputed
    (`ray_coefficients`), and a pair is evaluated as ``t = t0 + ta * ox + tb * oy`` (and u alike)
    in plain float64, left to right, by every form: the brute force over all pairs (numpy), the
    spatial index (`grid_kernels.scan_grid_one`, compiled: rays walk the grid cells and stop at
    the first hit) and the batched env's kernels, which therefore return the same distances bit
    for bit. A ray within 1e-6 rad of parallel to a segment ignores it: segments come from closed
    polygons and boxes, so such a ray still meets the neighbouring segment at the shared end point.

    Args:
        directions: (R, 2) unit directions.
        p, q: (E, 2) segment end points (obstacle edges, walls).
        max_range: the value returned where a ray hits nothing.
        index: use the spatial index (default: `spatial.use_index` of the segment count).
    """

    def __init__(self, directions: np.ndarray, p: np.ndarray, q: np.ndarray, max_range: float,
                 index: bool | None = None) -> None:
        self.directions = np.ascontiguousarray(directions, dtype=np.float64).reshape(-1, 2)
        p = np.asarray(p, dtype=np.float64).reshape(-1, 2)
        q = np.asarray(q, dtype=np.float64).reshape(-1, 2)
        self.p, self.q = p, q
        # (E, R, 6): a pair's six coefficients side by side (one cache line per pair)
        self.table = np.ascontiguousarray(np.stack(ray_coefficients(self.directions, p, q), axis=-1))
        self.coef = tuple(self.table[..., k] for k in range(6))
        self.max_range = float(max_range)
        self.n_rays = len(self.directions)
        self.n_segments = len(p)
        self.index = (spatial.use_index(len(p)) if index is None else bool(index)) and len(p) > 0
        self.grid = spatial.segment_grid(p, q) if self.index else spatial.empty_grid()

    @property
    def nbytes(self) -> int:
        """Bytes of the coefficient tables and the grid."""
        return int(self.table.nbytes) + self.grid.nbytes

    def __call__(self, origins: np.ndarray) -> np.ndarray:
        """(A, R) distance from each origin (A, 2) along each direction to the first segment."""
        o = np.ascontiguousarray(origins, dtype=np.float64).reshape(-1, 2)
        if self.n_segments == 0 or self.n_rays == 0:
            return np.full((len(o), self.n_rays), self.max_range)
        if self.index:
            from vistrack.envs.grid_kernels import scan_grid

            out = np.empty((len(o), self.n_rays))
            scan_grid(o, self.directions, self.table, self.grid.arrays, self.max_range, out)
            return out
        return self.brute(o)

    def brute(self, origins: np.ndarray) -> np.ndarray:
        """`__call__` by evaluating every (origin, segment, ray) triple (the reference)."""
        o = np.asarray(origins, dtype=np.float64).reshape(-1, 2)
        t0, ta, tb, u0, ua, ub = self.coef
        out = np.empty((len(o), self.n_rays))
        chunk = max(1, 2_000_000 // max(1, t0.size))  # bounded memory for many origins
        for k in range(0, len(o), chunk):
            ox, oy = o[k:k + chunk, 0, None, None], o[k:k + chunk, 1, None, None]
            t = t0 + ta * ox + tb * oy                              # (A, E, R)
            u = u0 + ua * ox + ub * oy
            np.putmask(t, (t < 0.0) | (u < 0.0) | (u > 1.0), np.inf)
            out[k:k + chunk] = np.minimum(t.min(axis=1), self.max_range)
        return out


def cast_rays(origins: np.ndarray, directions: np.ndarray, p: np.ndarray, q: np.ndarray,
              max_range: float) -> np.ndarray:
    """(A, R) distance from each origin along each unit direction to the first segment p-q
    (one-off form of `RayCaster`, which precomputes the parts that do not move)."""
    return RayCaster(directions, p, q, max_range)(np.atleast_2d(origins))
