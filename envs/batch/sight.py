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
from vistrack.envs.batch.kernel import kernel
from vistrack.envs.visibility import _ERR, Occluders, _exact_blocked

BATCH_INDEX_MIN = 400  # edges from which the batch's sight uses the index ("auto" mode; measured crossover ~300)


@numba.njit(cache=True, inline="always")
def _orient(ax, ay, bx, by, cx, cy):  # pragma: no cover - compiled
    left = (ax - cx) * (by - cy)
    right = (ay - cy) * (bx - cx)
    det = left - right
    return det, abs(det) > _ERR * (abs(left) + abs(right))


@numba.njit(cache=True, inline="always")
def _blocked_one(ax, ay, bx, by, px, py, qx, qy, lo, hi, edge_poly, n_polys, wind):  # pragma: no cover
    """(blocked, unsure) of segment a-b: the loop over edges that stops at the first certain
    crossing; `wind` (n_polys,) is scratch."""
    sx0, sx1 = min(ax, bx), max(ax, bx)
    sy0, sy1 = min(ay, by), max(ay, by)
    for p in range(n_polys):
        wind[p] = 0
    for e in range(len(px)):
        near = sx0 <= hi[e, 0] and sx1 >= lo[e, 0] and sy0 <= hi[e, 1] and sy1 >= lo[e, 1]
        straddle = (py[e] > ay) != (qy[e] > ay)
        if not (straddle or near):
            continue  # the edge neither winds around a nor meets the segment's box: no test reads it
        o3, c3 = _orient(px[e], py[e], qx[e], qy[e], ax, ay)
        if straddle:
            if not c3:
                return False, True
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
                return False, True
            if ((o1 > 0) != (o2 > 0)) and ((o3 > 0) != (o4 > 0)):
                return True, False  # a certain proper crossing: blocked whatever else holds
    for p in range(n_polys):
        if wind[p] != 0:  # no crossing, no touching: inside an obstacle iff a is
            return True, False
    return False, False


@kernel
def blocked_into(a, b, px, py, qx, qy, lo, hi, edge_poly, n_polys, wind, out, unsure):  # pragma: no cover
    """out[i], unsure[i] for segments a[i]-b[i] (N, 2): `unsure` rows need the exact test;
    `out` (blocked) is exact elsewhere. `wind`: (max(n_polys, 1),) int64 scratch. Compiled
    without numba's reference counting (it allocates nothing)."""
    for i in range(len(a)):
        out[i], unsure[i] = _blocked_one(a[i, 0], a[i, 1], b[i, 0], b[i, 1], px, py, qx, qy, lo, hi,
                                         edge_poly, n_polys, wind)


def blocked_float(a, b, px, py, qx, qy, lo, hi, edge_poly, n_polys):
    """(blocked, unsure): (N,) bool each, for segments a[i]-b[i] (N, 2) (`blocked_into` into new
    arrays)."""
    out = np.zeros(len(a), dtype=np.bool_)
    unsure = np.zeros(len(a), dtype=np.bool_)
    blocked_into(np.ascontiguousarray(a, dtype=np.float64), np.ascontiguousarray(b, dtype=np.float64),
                 px, py, qx, qy, lo, hi, edge_poly, n_polys, np.zeros(max(n_polys, 1), dtype=np.int64),
                 out, unsure)
    return out, unsure


@kernel
def los_rows(pos, rows, pi, pj, px, py, qx, qy, lo, hi, edge_poly, n_polys, wind, los,
             doubt):  # pragma: no cover - compiled
    """The LOS matrices of worlds `rows`: for each pair k (agents pi[k] < pj[k]) of world w,
    los[w, i, j] = los[w, j, i] = not blocked (the diagonal set True). Returns n, the number of
    (world, pair) whose float signs are uncertain, listed in doubt[:n] (M, 2) (the caller decides
    those exactly)."""
    a_count = pos.shape[1]
    n = 0
    for w in rows:
        for i in range(a_count):
            los[w, i, i] = True
        for k in range(len(pi)):
            i, j = pi[k], pj[k]
            blocked, unsure = _blocked_one(pos[w, i, 0], pos[w, i, 1], pos[w, j, 0], pos[w, j, 1], px, py, qx,
                                           qy, lo, hi, edge_poly, n_polys, wind)
            los[w, i, j] = los[w, j, i] = not blocked
            if unsure:
                doubt[n, 0], doubt[n, 1] = w, k
                n += 1
    return n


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
        self._wind = np.zeros(max(len(occ.polygons), 1), dtype=np.int64)
        self._doubt = np.zeros((0, 2), dtype=np.int64)

    def fill_los(self, pos: np.ndarray, rows: np.ndarray, pi: np.ndarray, pj: np.ndarray, los: np.ndarray) -> None:
        """In place: the LOS matrices los[w] (A, A) of worlds `rows` from positions `pos` (B, A, 2),
        for the agent pairs (pi[k], pj[k]) (int64 arrays), exactly (the uncertain ones by the exact
        test). One compiled call on small maps; on indexed maps through `sees`."""
        if self.index or self.occ.n_edges == 0 or not len(pi) or not len(rows):
            if len(rows):
                p = pos[rows]
                sees = self.sees(p[:, pi].reshape(-1, 2), p[:, pj].reshape(-1, 2)).reshape(len(rows), -1)
                block = np.ones((len(rows),) + los.shape[1:], dtype=bool)
                block[:, pi, pj] = sees
                block[:, pj, pi] = sees
                los[rows] = block
            return
        need = len(rows) * len(pi)
        if len(self._doubt) < need:
            self._doubt = np.zeros((need, 2), dtype=np.int64)
        n = los_rows(pos, rows, pi, pj, *self.args, self._wind, los, self._doubt)
        self.exact_rows += n
        for w, k in self._doubt[:n]:  # rare: only pairs whose float signs are uncertain
            i, j = pi[k], pj[k]
            los[w, i, j] = los[w, j, i] = not _exact_blocked(pos[w, i], pos[w, j], self.occ)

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
