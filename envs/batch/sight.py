"""Batched exact line of sight: the predicate of `vistrack.envs.visibility`, for N segments.

Frame and units as in `vistrack.envs.state`. Same definition as the scalar env: a segment sees
when it meets no obstacle's interior (touching the boundary does not block). Same decision
procedure as `visibility.blocked`: every test is the sign of an orientation determinant,
accepted in float64 only when it exceeds Shewchuk's forward error bound (`visibility._ERR`),
here in a compiled loop over segments x edges that stops at the first certain crossing. A row
with any uncertain sign (grazing a vertex, running along an edge, an end point on an edge: rare
in play) is decided again in exact rational arithmetic by `visibility._exact_blocked`, so the
answer is the exact one, as in the scalar env.

On maps of `BATCH_INDEX_MIN` edges or more (or as `vistrack.envs.spatial.index_mode` says) the
same tests run only on the edges of the grid cells along each segment (`grid_sight.blocked_grid`,
the scalar env's kernel on big maps): the answers are the same, exactly.

A torch or JAX port: the float part is the [N, E] orientation arrays of `visibility.blocked`
(already array-shaped); the exact fallback stays on the host for the few uncertain rows.
"""

from __future__ import annotations

import numba
import numpy as np

from vistrack.envs import spatial
from vistrack.envs.visibility import _ERR, Occluders, _exact_blocked

BATCH_INDEX_MIN = 400  # edges from which the batch's sight uses the index ("auto" mode; measured crossover ~300)


@numba.njit(cache=True, inline="always")
def _orient(ax, ay, bx, by, cx, cy):  # pragma: no cover - compiled
    left = (ax - cx) * (by - cy)
    right = (ay - cy) * (bx - cx)
    det = left - right
    return det, abs(det) > _ERR * (abs(left) + abs(right))


@numba.njit(cache=True)
def blocked_float(a, b, px, py, qx, qy, lo, hi, edge_poly, n_polys):  # pragma: no cover
    """(blocked, unsure): (N,) bool each, for segments a[i]-b[i] (N, 2). `unsure` rows need the
    exact test; `blocked` is exact elsewhere."""
    n = len(a)
    out = np.zeros(n, dtype=np.bool_)
    unsure = np.zeros(n, dtype=np.bool_)
    wind = np.zeros(max(n_polys, 1), dtype=np.int64)
    for i in range(n):
        ax, ay, bx, by = a[i, 0], a[i, 1], b[i, 0], b[i, 1]
        sx0, sx1 = min(ax, bx), max(ax, bx)
        sy0, sy1 = min(ay, by), max(ay, by)
        wind[:] = 0
        cross = False
        doubt = False
        for e in range(len(px)):
            near = sx0 <= hi[e, 0] and sx1 >= lo[e, 0] and sy0 <= hi[e, 1] and sy1 >= lo[e, 1]
            o3, c3 = _orient(px[e], py[e], qx[e], qy[e], ax, ay)
            straddle = (py[e] > ay) != (qy[e] > ay)
            if straddle:
                if not c3:
                    doubt = True
                    break
                if qy[e] > ay:
                    if o3 > 0:
                        wind[edge_poly[e]] += 1
                elif o3 < 0:
                    wind[edge_poly[e]] -= 1
            if near:
                o1, c1 = _orient(ax, ay, bx, by, px[e], py[e])
                o2, c2 = _orient(ax, ay, bx, by, qx[e], qy[e])
                o4, c4 = _orient(px[e], py[e], qx[e], qy[e], bx, by)
                if not (c1 and c2 and c3 and c4):
                    doubt = True
                    break
                if ((o1 > 0) != (o2 > 0)) and ((o3 > 0) != (o4 > 0)):
                    cross = True
                    break  # a certain proper crossing: blocked whatever else holds
        if cross:
            out[i] = True
        elif doubt:
            unsure[i] = True
        else:
            for p in range(n_polys):
                if wind[p] != 0:  # no crossing, no touching: inside an obstacle iff a is
                    out[i] = True
                    break
    return out, unsure


class SightKernel:
    """Line-of-sight tests against one map's obstacles.

    Args:
        occ: the map's `Occluders` (`TrackingMap.occluders`).
        index: use the spatial index (default: `spatial.use_index` of the edge count, with the
            batch's threshold `BATCH_INDEX_MIN`).
    """

    def __init__(self, occ: Occluders, index: bool | None = None) -> None:
        self.occ = occ
        self.index = (spatial.use_index(occ.n_edges, BATCH_INDEX_MIN) if index is None else bool(index)
                      ) and occ.n_edges > 0
        self.args = (occ.px, occ.py, occ.qx, occ.qy, np.ascontiguousarray(occ.lo),
                     np.ascontiguousarray(occ.hi), np.ascontiguousarray(occ.edge_poly, dtype=np.int64),
                     len(occ.polygons))
        if self.index:
            egrid, pgrid = occ.grids()
            self.grid_args = (occ.px, occ.py, occ.qx, occ.qy, occ.lo, occ.hi, occ.poly_start, occ.plo,
                              occ.phi, _ERR, egrid.arrays, pgrid.arrays)
        self.exact_rows = 0  # rows decided by the exact fallback so far (diagnostics)

    def sees(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """(N,) bool: whether a[i] sees b[i] (both (N, 2) float64)."""
        a = np.ascontiguousarray(a, dtype=np.float64)
        b = np.ascontiguousarray(b, dtype=np.float64)
        if self.occ.n_edges == 0 or len(a) == 0:
            return np.ones(len(a), dtype=bool)
        if self.index:
            from vistrack.envs.grid_sight import blocked_grid

            out, unsure = blocked_grid(a, b, *self.grid_args)
        else:
            out, unsure = blocked_float(a, b, *self.args)
        rows = np.flatnonzero(unsure)
        self.exact_rows += len(rows)
        for r in rows:  # rare: only rows whose float signs are uncertain
            out[r] = _exact_blocked(a[r], b[r], self.occ)
        return ~out
