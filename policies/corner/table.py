"""A tabulated corner game: the solver's answers cached on a scale-free grid, for fast lookups.

Why: `solve_grid` does ~400k cells/s on large batches, but one call costs 0.4-2 ms of CPU even
for one cell (class 1 / class 2; 0.1-20 ms before its loops were compiled, `kernels`), so a policy
that needs T* and the heading at a few corners every step cannot call it for every corner per
decision within the 1 ms budget.

What is cached: the corner game (solver frame of `vistrack.policies.corner`) is invariant
under scaling (T*(s p, s e) = s T*(p, e), same heading) and under the mirror across the
wedge's bisector, which maps the lower region L onto the upper region U. So for one wedge
angle theta_o and one speed ratio a = v_e / v_p the whole game is a function of three numbers,
the canonical pursuer in U:

    u_e = (psi_p + pi - psi_e) / (psi_p + pi),  u_p = psi_p / (pi - theta_o),  l = ln(r_p / r_e),

(u_e is the share of the turn the disc's far tangent has left before the evader hides: the
hidden boundary is the grid face u_e = 0, so T* -> 0 there is never interpolated across)

tabulated by `solve_grid` on a regular grid (`N_E` x `N_P` x `N_R` nodes,
l in [ln(1/32), ln 32]; beyond that range l is clamped). Each node stores the normalised time
tau = v_e T* / R_e (in [0, 1] for every finite T*: a finite T* never exceeds R_e / v_e), a
pursuer-wins flag (T* = inf), the strategy code and the unit heading.

A query looks at the 8 nodes of its grid cell (those with a non-zero trilinear weight):
* all of them finite, same strategy: T = R_e / v_e * (trilinear tau), the heading trilinear and
  re-normalised;
* all of them pursuer wins, same strategy: T = inf, the heading trilinear;
* otherwise the cell straddles a boundary where T* or the heading jumps (the race won or lost,
  class 2 turning into a win, one strategy giving way to another), and interpolating across it
  is what made the table's headings wrong there (up to 80 deg, and T = 885 s where T* = inf);
  such rows are solved exactly with `solve_grid` (one call for all of them, every wedge angle) when
  the query asks for it (``exact_unsure=True``, the default), else the nearest node's answer.

Nodes solved as queries meet them: `table` and `stack` (what the policies use) solve a node the
first time a query reads it, every new node of a query in one `solve_grid` call
(`vistrack.policies.corner.table_nodes`), bit for bit the node of the whole table
(`CornerTable.build`, which solves all 66k nodes at once in ~0.3 s and stays as the reference), so
the answers are the whole table's exactly (tests/policies/test_lazy_table.py). A decision pays for
the cells it reads (a few dozen nodes: ~1 ms) instead of 0.3 s per new table; on a map with many
wedge angles (a random map has ~90 bins of 2 degrees, `map_corners.WEDGE_BIN`) the whole tables
would cost ~30 s per speed ratio and 240 MB, of which a run meets a small part (8 starts of the
2,016-vertex map: 528 nodes). Memory holds the nodes solved (pages mapped as written).

Exact, not interpolated: a pursuer in S* (or at O) gets T = inf and the heading towards O
(the solver's convention); a hidden evader (psi_e > psi_p + pi for the canonical pursuer)
gets T = 0 and a zero heading; an evader at O gets T = 0.

Accuracy (tests/policies/test_game_table.py, scripts/field_table_accuracy.py): against
`solve_grid` at 4000 random configurations per game the finite / win verdict always agrees,
T is within 1% for > 99.6% (at most 5% off) and the heading within 5 deg for > 99.9%; the
pursuit fields' headings on `pillars` and `office` agree with ``exact=True`` within 5 deg in
99.9-100% of states (before cells across jumps were solved: 94-96%, up to 87 deg off). About
6% of local games fall in such cells; solving them costs the fields ~0.3 ms per decision
(0.63 ms instead of 0.32). The corner pursuer's guarantee never uses the table: it calls the
exact solver.
"""

from __future__ import annotations

import math
import mmap
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from vistrack.policies.corner import kernels
from vistrack.policies.corner.geometry import ANGLE_TOL, STRATEGIES
from vistrack.policies.corner.grid import solve_grid
from vistrack.policies.corner.table_nodes import (
    COLUMNS,
    L_MAX,
    L_MIN,
    N_E,
    N_P,
    N_R,
    NODES,
    U_EPS,
    column_of,
    fill_failed,
    solve_nodes,
    solve_robust,
)

_CACHE_SIZE = 128
_OFFSETS = kernels.cell_offsets(N_P, N_R)
_STAR, _HIDDEN, _OBSTACLE = (STRATEGIES.index(s) for s in ("star", "hidden", "obstacle"))


@dataclass(frozen=True, eq=False)
class CornerTable:
    """The corner game of one wedge angle and speed ratio on the scale-free grid.

    Attributes:
        wedge_angle: theta_o in rad.
        ratio: a = v_e / v_p.
        values: (N_E * N_P * N_R, COLUMNS) per node (C order over u_e, u_p, l): tau, the
            canonical unit heading, the pursuer-wins flag and the strategy code.
        solver_failures: nodes at which `solve_grid` raised (a solver bug); they copy the
            nearest answered node along u_e.
    """

    wedge_angle: float
    ratio: float
    values: np.ndarray
    solver_failures: int = 0

    @classmethod
    def build(cls, wedge_angle: float, ratio: float) -> CornerTable:
        """Tabulate with `solve_grid` (~66k cells in 8 chunks, ~0.3 s)."""
        th = float(wedge_angle)
        up = np.linspace(U_EPS, 1 - U_EPS, N_P) * (math.pi - th)
        ue = np.linspace(U_EPS, 1 - U_EPS, N_E)
        rr = np.exp(np.linspace(L_MIN, L_MAX, N_R))
        fe, pp, r = np.meshgrid(ue, up, rr, indexing="ij")
        pe = pp + math.pi - fe * (pp + math.pi)  # psi_e from the turn left, u_e
        pe = np.minimum(pe, 2 * math.pi - th - U_EPS)  # beyond the far edge: the edge itself
        e = np.stack([np.cos(pe), np.sin(pe)], axis=-1).reshape(-1, 2)
        p = (r[..., None] * np.stack([np.cos(pp), np.sin(pp)], axis=-1)).reshape(-1, 2)
        parts = [solve_robust(pc, ec, th, float(ratio))
                 for pc, ec in zip(np.array_split(p, 8), np.array_split(e, 8), strict=True)]
        time, code, heading = (np.concatenate(x) for x in zip(*parts, strict=True))
        wins = np.isinf(time)
        tau = np.where(wins | (code == _HIDDEN), 0.0, float(ratio) * time)  # |e| = 1 at every node
        values = np.concatenate([tau[:, None], heading, wins[:, None], code[:, None]], axis=1)
        values = values.reshape(N_E, N_P, N_R, COLUMNS)
        failed = ~np.isfinite(values).all(axis=-1) | (code.reshape(N_E, N_P, N_R) < 0)
        if failed.any():  # nodes the solver could not answer: copy the nearest answered node in u_e
            for i, j, k in zip(*np.nonzero(failed), strict=True):
                ok = np.nonzero(~failed[:, j, k])[0]
                values[i, j, k] = (values[ok[np.argmin(np.abs(ok - i))], j, k] if len(ok)
                                   else (1.0, 0.0, 0.0, 0.0, float(_HIDDEN)))
        return cls(th, float(ratio), values.reshape(-1, COLUMNS), int(failed.sum()))

    def query(self, pursuers: np.ndarray, evaders: np.ndarray, *, v_e: float,
              exact_unsure: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """(T*, heading) for (K, 2) pursuers against (K, 2) evaders, solver frame.

        Args:
            pursuers, evaders: positions in the solver frame of this table's wedge; both
                in free space (points inside the obstacle get T = 0).
            v_e: the evader's speed (v_p = v_e / ratio is implied).
            exact_unsure: solve the rows whose grid cell straddles a jump of T* or of the
                strategy exactly (module docstring); False: the nearest node's answer there.

        Returns:
            time (K,) in s and heading (K, 2) unit vectors (zero where T = 0).
        """
        p = np.asarray(pursuers, dtype=np.float64).reshape(-1, 2)
        e = np.asarray(evaders, dtype=np.float64).reshape(-1, 2)
        th = np.full(len(p), self.wedge_angle)
        time, heading, unsure, _ = _query(self.values, np.zeros(len(p), dtype=np.int64), th, p, e, v_e)
        if exact_unsure:
            _solve_unsure(time, heading, unsure, th, p, e, self.ratio, v_e)
        return time, heading


    def surely_wins(self, pursuers: np.ndarray, evaders: np.ndarray) -> np.ndarray:
        """(K,) True where the table says T* = inf without doubt: the pursuer in S*, or every
        node of the grid cell a pursuer win of one strategy (no exact solve)."""
        p = np.asarray(pursuers, dtype=np.float64).reshape(-1, 2)
        e = np.asarray(evaders, dtype=np.float64).reshape(-1, 2)
        time, _, unsure, _ = _query(self.values, np.zeros(len(p), dtype=np.int64), np.full(len(p), self.wedge_angle),
                                 p, e, 1.0)
        return np.isinf(time) & ~unsure


class TableStack:
    """Several tables (one speed ratio, several wedge angles) queried in one vectorised call, their
    nodes solved as the queries meet them.

    A query reads the 8 nodes of each row's grid cell; the nodes it reads that no query has read
    before are solved first, all of them (every table) in one `solve_grid` call
    (`table_nodes.solve_nodes`), and the query is then answered from the table as usual. A node's
    value is the whole-table build's (`CornerTable.build`) bit for bit, so every answer is exactly
    the built table's, but a decision pays for the few cells it meets (~1 ms for a few dozen nodes)
    instead of 0.3 s per table, and memory holds the nodes met (`_lazy_zeros`).

    Args:
        wedges: the wedge angle of each table (group).
        ratio: the speed ratio a = v_e / v_p.

    Attributes:
        values: (len(wedges) * NODES, COLUMNS) the tables' nodes (table g from g * NODES; zeros
            where not solved yet).
        solved: (len(wedges) * NODES,) which nodes are solved.
        nodes_solved: how many nodes have been solved so far (all tables).
        solver_failures: nodes at which `solve_grid` raised (copied from their u_e column).
    """

    def __init__(self, wedges: tuple[float, ...], ratio: float) -> None:
        self.wedges = np.array(wedges, dtype=np.float64)
        self.ratio = float(ratio)
        self.values = _lazy_zeros((len(wedges) * NODES, COLUMNS), np.float64)
        self.solved = _lazy_zeros((len(wedges) * NODES,), np.bool_)
        self.nodes_solved = 0
        self.solver_failures = 0
        self._failed: set[int] = set()

    @property
    def complete(self) -> bool:
        """Whether every node of every table is solved."""
        return self.nodes_solved == len(self.solved)

    def query(self, group: np.ndarray, pursuers: np.ndarray, evaders: np.ndarray, *,
              v_e: float, exact_unsure: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """Like `CornerTable.query`, row k in the frame of table `group[k]`."""
        time, heading, unsure = self.lookup(group, pursuers, evaders, v_e=v_e)
        if exact_unsure:
            self.solve(unsure, time, heading, group, pursuers, evaders, v_e=v_e)
        return time, heading

    def lookup(self, group: np.ndarray, pursuers: np.ndarray, evaders: np.ndarray, *,
               v_e: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """`query` without the exact solves: (time, heading, unsure), the unsure rows with the
        nearest node's answer (for callers that solve only the unsure rows they need, `solve`)."""
        g = np.asarray(group, dtype=np.int64)
        p = np.asarray(pursuers, dtype=np.float64).reshape(-1, 2)
        e = np.asarray(evaders, dtype=np.float64).reshape(-1, 2)
        time, heading, unsure, cell = _query(self.values, g * NODES, self.wedges[g], p, e, v_e, self.solved)
        if self.fill(cell):  # some rows read unsolved nodes: solve them, read again
            time, heading, unsure, cell = _query(self.values, g * NODES, self.wedges[g], p, e, v_e, self.solved)
        return time, heading, unsure

    def surely_wins(self, group: np.ndarray, pursuers: np.ndarray, evaders: np.ndarray) -> np.ndarray:
        """Like `CornerTable.surely_wins`, row k in the frame of table `group[k]`."""
        time, _, unsure = self.lookup(group, pursuers, evaders, v_e=1.0)
        return np.isinf(time) & ~unsure

    def fill(self, cell: np.ndarray) -> bool:
        """Solve the unsolved nodes of the grid cells starting at flat nodes `cell` (-1: none);
        True if there were any."""
        first = cell[cell >= 0]
        if len(first) == 0:
            return False
        nodes = (first[:, None] + _OFFSETS).ravel()
        nodes = np.unique(nodes[~self.solved[nodes]])
        if len(nodes) == 0:
            return False
        for node in {int(n) - int(n) % NODES + int(n) % (N_P * N_R) for n in self._solve(nodes)}:
            column = column_of(node)  # a failure copies from its u_e column: solve all of it
            self._solve(column[~self.solved[column]])
            values = self.values[column]
            fill_failed(values, np.array([int(n) in self._failed for n in column]))
            self.values[column] = values
        return True

    def _solve(self, nodes: np.ndarray) -> np.ndarray:
        """Solve flat nodes (all tables), store them; returns the ones that failed."""
        if len(nodes) == 0:
            return nodes
        values, failed = solve_nodes(self.wedges[nodes // NODES], nodes % NODES, self.ratio)
        self.values[nodes] = values
        self.solved[nodes] = True
        self.nodes_solved += len(nodes)
        self.solver_failures += int(failed.sum())
        self._failed.update(int(n) for n in nodes[failed])
        return nodes[failed]

    def solve(self, rows: np.ndarray, time: np.ndarray, heading: np.ndarray, group: np.ndarray,
              pursuers: np.ndarray, evaders: np.ndarray, *, v_e: float) -> None:
        """Overwrite time and heading of `rows` (a bool mask or indices) with `solve_grid`'s answers
        (one call; a row's answer never depends on the other rows)."""
        mask = np.zeros(len(time), dtype=bool)
        mask[rows] = True
        p = np.asarray(pursuers, dtype=np.float64).reshape(-1, 2)
        e = np.asarray(evaders, dtype=np.float64).reshape(-1, 2)
        _solve_unsure(time, heading, mask, self.wedges[np.asarray(group, dtype=np.int64)], p, e, self.ratio, v_e)


class GameTable:
    """The table of one wedge angle and speed ratio with `CornerTable`'s queries and answers, its
    nodes solved as queries meet them (a one-table `TableStack`): what `table` returns.

    Args:
        wedge_angle: theta_o in rad.
        ratio: a = v_e / v_p.
    """

    def __init__(self, wedge_angle: float, ratio: float) -> None:
        self.wedge_angle = float(wedge_angle)
        self.ratio = float(ratio)
        self.stack = TableStack((self.wedge_angle,), self.ratio)

    def query(self, pursuers: np.ndarray, evaders: np.ndarray, *, v_e: float,
              exact_unsure: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """`CornerTable.query`'s answers."""
        p = np.asarray(pursuers, dtype=np.float64).reshape(-1, 2)
        return self.stack.query(np.zeros(len(p), dtype=np.int64), p, evaders, v_e=v_e, exact_unsure=exact_unsure)

    def surely_wins(self, pursuers: np.ndarray, evaders: np.ndarray) -> np.ndarray:
        """`CornerTable.surely_wins`'s answers."""
        p = np.asarray(pursuers, dtype=np.float64).reshape(-1, 2)
        return self.stack.surely_wins(np.zeros(len(p), dtype=np.int64), p, evaders)


def _all_solved(n: int) -> np.ndarray:
    """(n,) True: the solved flags of a whole table (cached per size)."""
    flags = _ALL_SOLVED.get(n)
    if flags is None:
        flags = _ALL_SOLVED[n] = np.ones(n, dtype=np.bool_)
    return flags


_ALL_SOLVED: dict[int, np.ndarray] = {}


def _lazy_zeros(shape: tuple[int, ...], dtype: type) -> np.ndarray:
    """A zero array whose memory pages are mapped only when first written, 4 kB at a time: an
    anonymous mmap, not numpy's own allocation, which asks for 2 MB huge pages on arrays of 4 MB or
    more (a node written into an untouched huge page made the kernel clear 2 MB: 80 scattered
    nodes of 90 tables cost ~0.1-0.8 s instead of ~0.3 ms)."""
    count = math.prod(shape)
    if not hasattr(mmap, "MAP_PRIVATE"):  # not a POSIX system: numpy's zeros
        return np.zeros(shape, dtype=dtype)
    # private: a forked process gets its own copy on write, never the parent's later nodes
    buf = mmap.mmap(-1, max(1, count * np.dtype(dtype).itemsize), flags=mmap.MAP_PRIVATE)
    return np.frombuffer(buf, dtype=dtype, count=count).reshape(shape)


def _query(values: np.ndarray, base: np.ndarray, th: np.ndarray, p: np.ndarray, e: np.ndarray,
           v_e: float, solved: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Rows k: pursuer p[k] and evader e[k] in the frame of wedge th[k], table at node base[k]
    (`solved`: which nodes of `values` are; None: all of them).

    Returns (time, heading, unsure, cell): unsure rows carry the nearest node's answer; cell[k] the
    first flat node of the grid cell row k read if one of its nodes is not solved (that row's answer
    is then not the table's), else -1. Row by row in
    the compiled `kernels.table_query`: the mirror of L onto U, the reduced coordinates
    (u_e, u_p, l) and their grid cell, star / hidden decided exactly (module docstring)."""
    if solved is None:
        solved = _all_solved(len(values))
    return kernels.table_query(values, solved, np.ascontiguousarray(base, dtype=np.int64),
                               np.ascontiguousarray(th, dtype=np.float64), np.ascontiguousarray(p),
                               np.ascontiguousarray(e), float(v_e), N_E, N_P, N_R, L_MIN, L_MAX, ANGLE_TOL)


def _solve_unsure(time: np.ndarray, heading: np.ndarray, unsure: np.ndarray, th: np.ndarray, p: np.ndarray,
                  e: np.ndarray, ratio: float, v_e: float) -> None:
    """Overwrite the unsure rows with `solve_grid`'s answers (one call for every wedge angle: row k in
    the frame of th[k]; each row's answer is the same whichever rows share the call)."""
    rows = np.nonzero(unsure)[0]
    if len(rows) == 0:
        return
    try:
        sol = solve_grid(p[rows], e[rows], wedge_angle=th[rows], v_p=v_e / ratio, v_e=v_e)
    except RuntimeError:  # the solver found no strategy for some row (its bug): solve them one by one
        _solve_one_by_one(time, heading, rows, th, p, e, ratio, v_e)
        return
    ok = sol.code != _OBSTACLE
    time[rows[ok]] = sol.time[ok]
    heading[rows[ok]] = np.nan_to_num(sol.heading[ok])


def _solve_one_by_one(time: np.ndarray, heading: np.ndarray, rows: np.ndarray, th: np.ndarray, p: np.ndarray,
                      e: np.ndarray, ratio: float, v_e: float) -> None:
    """`_solve_unsure` row by row: a row the solver cannot answer keeps the nearest node's answer
    (the same rows as in any other call: an answer never depends on the rows beside it)."""
    for k in rows:
        try:
            sol = solve_grid(p[k], e[k], wedge_angle=float(th[k]), v_p=v_e / ratio, v_e=v_e)
        except RuntimeError:
            continue
        if sol.code[0] != _OBSTACLE:
            time[k] = sol.time[0]
            heading[k] = np.nan_to_num(sol.heading[0])


_TABLES: OrderedDict[tuple[float, float], GameTable] = OrderedDict()


def table(wedge_angle: float, ratio: float) -> GameTable:
    """The (cached) table for one wedge angle and speed ratio, its nodes solved as queries meet
    them (the answers of `CornerTable.build`'s whole table)."""
    key = (float(wedge_angle), float(ratio))
    t = _TABLES.get(key)
    if t is None:
        t = GameTable(*key)
        _TABLES[key] = t
        while len(_TABLES) > _CACHE_SIZE:
            _TABLES.popitem(last=False)
    else:
        _TABLES.move_to_end(key)
    return t


_STACKS: OrderedDict[tuple[tuple[float, ...], float], TableStack] = OrderedDict()


def stack(wedges: tuple[float, ...], ratio: float) -> TableStack:
    """The (cached) stack of the tables of `wedges` (in that order) for one speed ratio."""
    key = (tuple(float(w) for w in wedges), float(ratio))
    st = _STACKS.get(key)
    if st is None:
        st = TableStack(*key)
        _STACKS[key] = st
        while len(_STACKS) > 16:
            _STACKS.popitem(last=False)
    else:
        _STACKS.move_to_end(key)
    return st


_WARM: list[bool] = []


def warm_up() -> None:
    """Load the compiled kernels of table queries and of `solve_grid`'s branches (numba's on-disk
    cache, ~30-90 ms once per process) with a throwaway table, so that a process's first decision
    does not pay for them: a spread of its nodes (every strategy) solved, exact rows queried. Once
    per process."""
    if _WARM:
        return
    _WARM.append(True)
    st = TableStack((math.pi / 2,), 0.8)
    st._solve(np.arange(0, NODES, 97, dtype=np.int64))
    ang = np.linspace(0.05, 1.45 * math.pi, 24)
    e = np.stack([np.cos(ang), np.sin(ang)], axis=1) * 2.0
    p = np.stack([np.cos(ang[::-1]), np.sin(ang[::-1])], axis=1) * np.linspace(0.2, 6.0, 24)[:, None]
    st.query(np.zeros(len(p), dtype=np.int64), p, e, v_e=0.8)
