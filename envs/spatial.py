"""Uniform grids over a map's segments, boxes and points: the spatial index of line of sight, range
scans, nearest corners and the batched broad phase (built here in numpy; queried by the compiled
kernels of `vistrack.envs.grid_kernels`).

Frame: the caller's (world metres for sight and contact, map-size units for the observation's
scans and corners). A `Grid` has square cells of side ``h`` from the origin ``(x0, y0)``, ``nx``
by ``ny`` of them; cell (i, j) is the closed box [x0 + i h, x0 + (i + 1) h] x [y0 + j h,
y0 + (j + 1) h] and has the flat index ``j * nx + i``. Its items are ``items[start[c]:start[c + 1]]``
(compressed rows), in ascending item order.

Conservative registration: a segment is registered in every cell that comes within ``tol`` of it,
a box in every cell it meets, a point in the one cell that holds it; a query visits every cell that
its own geometry comes within ``tol`` of. ``tol`` (`TOL` times the largest coordinate magnitude,
at least 1) is far above the float error of computing a cell index or a ray-edge intersection
(about 1e-9 of it; see the kernels), so an item that touches a query, or that float arithmetic
could make touch it, is always among the candidates. The kernels then apply the brute-force
predicate, with the brute force's arithmetic, to the candidates only: their answers are the
brute-force answers (see `vistrack.envs.grid_kernels` for each query's argument).

Index or brute force: `use_index(n)` decides for a structure of n items; `index_mode` overrides it
in a ``with`` block (``"brute"``: the brute-force paths, the benchmarks' peer and the tests'
reference; ``"grid"``: the index even on tiny maps). Structures read the mode when they are built.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Iterator
from contextvars import ContextVar
from dataclasses import dataclass

import numpy as np

TOL = 1e-6  # grid tolerance per unit of the largest coordinate magnitude (float error is ~1e-9 of it)
INDEX_MIN_ITEMS = 200  # "auto": structures with fewer items keep the brute force (no gain, no numba)
MAX_CELLS_PER_ITEM = 4  # grids stay small: at most this many cells per item (plus 64)
MODES = ("auto", "grid", "brute")
_MODE: ContextVar[str] = ContextVar("vistrack_spatial_mode", default="auto")


@contextlib.contextmanager
def index_mode(mode: str) -> Iterator[None]:
    """Within the block, structures built choose by `mode`: "auto" (by size), "grid", "brute"."""
    if mode not in MODES:
        raise ValueError(f"index mode must be one of {MODES}, got {mode!r}")
    token = _MODE.set(mode)
    try:
        yield
    finally:
        _MODE.reset(token)


def use_index(n_items: int, min_items: int = INDEX_MIN_ITEMS) -> bool:
    """Whether a structure of `n_items` items built now uses the grid (see `index_mode`)."""
    mode = _MODE.get()
    if mode == "auto":
        return n_items >= min_items
    return mode == "grid"


@dataclass(frozen=True, eq=False)
class Grid:
    """A uniform grid with its compressed cell lists (see the module docstring).

    Attributes:
        meta: float64 (x0, y0, h, tol).
        dims: int64 (nx, ny).
        start: int64 (nx * ny + 1,) offsets into `items`.
        items: int64 item indices, cell by cell, ascending within a cell.
    """

    meta: np.ndarray
    dims: np.ndarray
    start: np.ndarray
    items: np.ndarray

    @property
    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(meta, dims, start, items): the form the kernels take."""
        return self.meta, self.dims, self.start, self.items

    @property
    def nbytes(self) -> int:
        return int(self.meta.nbytes + self.dims.nbytes + self.start.nbytes + self.items.nbytes)

    def cell_items(self, i: int, j: int) -> np.ndarray:
        c = j * int(self.dims[0]) + i
        return self.items[self.start[c]:self.start[c + 1]]


def empty_grid() -> Grid:
    """A 1 x 1 grid without items (what the kernels get when a structure has no index)."""
    return Grid(np.array([0.0, 0.0, 1.0, TOL]), np.array([1, 1], dtype=np.int64),
                np.zeros(2, dtype=np.int64), np.zeros(0, dtype=np.int64))


def _layout(lo: np.ndarray, hi: np.ndarray, n_items: int, per_cell: float,
            magnitude: float) -> tuple[float, float, float, float, int, int]:
    """(x0, y0, h, tol, nx, ny) of a grid over the box lo-hi for `n_items` items, about
    `per_cell` items per cell on average, at most MAX_CELLS_PER_ITEM cells per item."""
    tol = TOL * max(1.0, magnitude)
    x0, y0 = float(lo[0]) - 2 * tol, float(lo[1]) - 2 * tol
    w = max(float(hi[0]) + 2 * tol - x0, 4 * tol)
    ht = max(float(hi[1]) + 2 * tol - y0, 4 * tol)
    n = max(n_items, 1)
    h = math.sqrt(w * ht * per_cell / n)
    h = max(h, math.sqrt(w * ht / (MAX_CELLS_PER_ITEM * n + 64)), max(w, ht) / 4096, 64 * tol)
    nx, ny = max(1, math.ceil(w / h)), max(1, math.ceil(ht / h))
    return x0, y0, h, tol, nx, ny


def _csr(cells: np.ndarray, items: np.ndarray, n_cells: int) -> tuple[np.ndarray, np.ndarray]:
    order = np.lexsort((items, cells))
    cells, items = cells[order], items[order]
    keep = np.ones(len(cells), dtype=bool)
    keep[1:] = (cells[1:] != cells[:-1]) | (items[1:] != items[:-1])
    cells, items = cells[keep], items[keep]
    start = np.searchsorted(cells, np.arange(n_cells + 1)).astype(np.int64)
    return start, np.ascontiguousarray(items, dtype=np.int64)


def _index_range(lo: np.ndarray, hi: np.ndarray, origin: float, h: float,
                 n: int) -> tuple[np.ndarray, np.ndarray]:
    """Cell index ranges [i0, i1] of intervals [lo, hi] (clipped to the grid)."""
    i0 = np.clip(np.floor((lo - origin) / h), 0, n - 1).astype(np.int64)
    i1 = np.clip(np.floor((hi - origin) / h), 0, n - 1).astype(np.int64)
    return i0, i1


def _expand(counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(owner, k): for each owner o, k runs over range(counts[o])."""
    owner = np.repeat(np.arange(len(counts)), counts)
    first = np.cumsum(counts) - counts
    return owner, np.arange(len(owner)) - first[owner]


def segment_cells(p: np.ndarray, q: np.ndarray, meta: np.ndarray, dims: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
    """(segment, cell) pairs: every cell within tol of segment p[k]-q[k] (p, q: (E, 2)).

    Column by column: the segment's y-range over the column's x-window widened by tol (the end
    points' t clipped to [0, 1], so steep segments stay exact), widened by tol again.
    """
    x0, y0, h, tol = (float(v) for v in meta)
    nx, ny = int(dims[0]), int(dims[1])
    px, py, qx, qy = p[:, 0], p[:, 1], q[:, 0], q[:, 1]
    xlo, xhi = np.minimum(px, qx), np.maximum(px, qx)
    c0, c1 = _index_range(xlo - tol, xhi + tol, x0, h, nx)
    seg, k = _expand(c1 - c0 + 1)
    col = c0[seg] + k
    wx0 = np.maximum(x0 + col * h - tol, xlo[seg])
    wx1 = np.minimum(x0 + (col + 1) * h + tol, xhi[seg])
    dx, dy = (qx - px)[seg], (qy - py)[seg]
    vertical = dx == 0.0
    safe = np.where(vertical, 1.0, dx)
    ta = np.clip(np.where(vertical, 0.0, (wx0 - px[seg]) / safe), 0.0, 1.0)
    tb = np.clip(np.where(vertical, 1.0, (wx1 - px[seg]) / safe), 0.0, 1.0)
    ya, yb = py[seg] + ta * dy, py[seg] + tb * dy
    r0, r1 = _index_range(np.minimum(ya, yb) - tol, np.maximum(ya, yb) + tol, y0, h, ny)
    pair, k2 = _expand(r1 - r0 + 1)
    return seg[pair], (r0[pair] + k2) * nx + col[pair]


def segment_grid(p: np.ndarray, q: np.ndarray, per_cell: float = 2.0) -> Grid:
    """A grid of segments p[k]-q[k] ((E, 2) each), registered in every cell within tol."""
    p = np.asarray(p, dtype=np.float64).reshape(-1, 2)
    q = np.asarray(q, dtype=np.float64).reshape(-1, 2)
    if not len(p):
        return empty_grid()
    pts = np.concatenate([p, q])
    x0, y0, h, tol, nx, ny = _layout(pts.min(axis=0), pts.max(axis=0), len(p), per_cell,
                                     float(np.abs(pts).max()))
    meta, dims = np.array([x0, y0, h, tol]), np.array([nx, ny], dtype=np.int64)
    seg, cell = segment_cells(p, q, meta, dims)
    start, items = _csr(cell, seg, nx * ny)
    return Grid(meta, dims, start, items)


def box_grid(lo: np.ndarray, hi: np.ndarray, per_cell: float = 2.0, magnitude: float | None = None) -> Grid:
    """A grid of closed boxes [lo[k], hi[k]] ((M, 2) each), registered in every cell they meet."""
    lo = np.asarray(lo, dtype=np.float64).reshape(-1, 2)
    hi = np.asarray(hi, dtype=np.float64).reshape(-1, 2)
    if not len(lo):
        return empty_grid()
    mag = float(max(np.abs(lo).max(), np.abs(hi).max())) if magnitude is None else magnitude
    x0, y0, h, tol, nx, ny = _layout(lo.min(axis=0), hi.max(axis=0), len(lo), per_cell, mag)
    i0, i1 = _index_range(lo[:, 0], hi[:, 0], x0, h, nx)
    j0, j1 = _index_range(lo[:, 1], hi[:, 1], y0, h, ny)
    box, k = _expand((i1 - i0 + 1) * (j1 - j0 + 1))
    width = (i1 - i0 + 1)[box]
    cell = (j0[box] + k // width) * nx + i0[box] + k % width
    start, items = _csr(cell, box, nx * ny)
    return Grid(np.array([x0, y0, h, tol]), np.array([nx, ny], dtype=np.int64), start, items)


def point_grid(pts: np.ndarray, per_cell: float = 2.0) -> Grid:
    """A grid of points (N, 2), each in the one cell its floored coordinates name."""
    pts = np.asarray(pts, dtype=np.float64).reshape(-1, 2)
    if not len(pts):
        return empty_grid()
    x0, y0, h, tol, nx, ny = _layout(pts.min(axis=0), pts.max(axis=0), len(pts), per_cell,
                                     float(np.abs(pts).max()))
    i, _ = _index_range(pts[:, 0], pts[:, 0], x0, h, nx)
    j, _ = _index_range(pts[:, 1], pts[:, 1], y0, h, ny)
    start, items = _csr(j * nx + i, np.arange(len(pts)), nx * ny)
    return Grid(np.array([x0, y0, h, tol]), np.array([nx, ny], dtype=np.int64), start, items)
