"""The nodes of the tabulated corner game (`vistrack.policies.corner.table`), solved a few at a time.

Frame and reduced coordinates as in `vistrack.policies.corner.table`: for one wedge angle theta_o
and speed ratio a = v_e / v_p, node (i, j, k) of the `N_E` x `N_P` x `N_R` grid (C order, flat
index i * N_P * N_R + j * N_R + k) is the canonical pursuer at psi_p = u_p[j] (pi - theta_o),
r_p = exp(l[k]) against the evader on the unit circle at psi_e = psi_p + pi - u_e[i] (psi_p + pi)
(capped at the far edge). `solve_nodes` solves any set of nodes of any tables in one `solve_grid`
call (a wedge angle per row), with the whole table build's own arithmetic per node: the node's
point from the same 1-D grids and the same element-wise operations, and `solve_grid`, whose rows
never depend on the other rows of the call. So a node solved alone is bit for bit the node of
`CornerTable.build` (tests/policies/test_lazy_table.py compares every node of whole tables).

A node the solver cannot answer (its bug; none is known) copies the nearest answered node of its
u_e column, as the build does; that needs the whole column, so `TableStack` then solves the
column (`column_of`).
"""

from __future__ import annotations

import math

import numpy as np

from vistrack.policies.corner.geometry import STRATEGIES
from vistrack.policies.corner.grid import solve_grid

N_E, N_P, N_R = 49, 33, 41
NODES = N_E * N_P * N_R
L_MIN, L_MAX = math.log(1 / 32), math.log(32.0)
COLUMNS = 5  # per node: tau, heading x, heading y, pursuer wins (0/1), strategy code
U_EPS = 1e-9  # keeps grid nodes off the obstacle's edges by roundoff
HIDDEN = STRATEGIES.index("hidden")
FAILED_NODE = (1.0, 0.0, 0.0, 0.0, float(HIDDEN))
"""What a node gets when its whole u_e column failed."""


def node_points(wedge: np.ndarray, nodes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Canonical (pursuer, evader) positions (n, 2) of flat node indices `nodes` (n,), node m in
    the table of wedge angle wedge[m] (module docstring; the build's arithmetic element by element)."""
    th = np.asarray(wedge, dtype=np.float64)
    i, j, k = np.unravel_index(np.asarray(nodes, dtype=np.int64), (N_E, N_P, N_R))
    fe = np.linspace(U_EPS, 1 - U_EPS, N_E)[i]
    pp = np.linspace(U_EPS, 1 - U_EPS, N_P)[j] * (math.pi - th)
    r = np.exp(np.linspace(L_MIN, L_MAX, N_R))[k]
    pe = pp + math.pi - fe * (pp + math.pi)
    pe = np.minimum(pe, 2 * math.pi - th - U_EPS)
    e = np.stack([np.cos(pe), np.sin(pe)], axis=-1)
    p = r[:, None] * np.stack([np.cos(pp), np.sin(pp)], axis=-1)
    return np.ascontiguousarray(p), np.ascontiguousarray(e)


def node_values(time: np.ndarray, code: np.ndarray, heading: np.ndarray, ratio: float
                ) -> tuple[np.ndarray, np.ndarray]:
    """The stored columns (n, COLUMNS) of solved nodes and which of them failed (n,)."""
    wins = np.isinf(time)
    tau = np.where(wins | (code == HIDDEN), 0.0, float(ratio) * time)  # |e| = 1 at every node
    values = np.concatenate([tau[:, None], heading, wins[:, None], code[:, None]], axis=1)
    failed = ~np.isfinite(values).all(axis=-1) | (code < 0)
    return values, failed


def solve_nodes(wedge: np.ndarray, nodes: np.ndarray, ratio: float) -> tuple[np.ndarray, np.ndarray]:
    """`node_values` of flat nodes `nodes` (n,) of the tables of wedge[m] (n,) for speed ratio a
    (v_p = 1, v_e = a), in one `solve_grid` call (bisected around a row it cannot answer)."""
    p, e = node_points(wedge, nodes)
    time, code, heading = solve_robust(p, e, np.asarray(wedge, dtype=np.float64), float(ratio))
    return node_values(time, code, heading, ratio)


def solve_robust(p: np.ndarray, e: np.ndarray, theta: float | np.ndarray, ratio: float
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """`solve_grid` on a batch (theta one wedge angle or one per row); if it raises for some cell,
    bisect the batch so that only the offending cells are left out (time nan, code -1, heading nan)."""
    try:
        sol = solve_grid(p, e, wedge_angle=theta, v_p=1.0, v_e=ratio)
        return sol.time, sol.code, np.nan_to_num(sol.heading)
    except RuntimeError:
        if len(p) == 1:
            return np.full(1, np.nan), np.full(1, -1), np.full((1, 2), np.nan)
    h = len(p) // 2
    th = np.broadcast_to(np.asarray(theta, dtype=np.float64), (len(p),))
    a = solve_robust(p[:h], e[:h], th[:h] if np.ndim(theta) else theta, ratio)
    b = solve_robust(p[h:], e[h:], th[h:] if np.ndim(theta) else theta, ratio)
    return tuple(np.concatenate([x, y]) for x, y in zip(a, b, strict=True))  # type: ignore[return-value]


def column_of(node: int) -> np.ndarray:
    """The flat nodes (N_E,) of the u_e column through flat node `node`, in u_e order (flat over
    several tables: table t's nodes from t * NODES)."""
    node = int(node)
    return node - node % NODES + node % (N_P * N_R) + np.arange(N_E, dtype=np.int64) * (N_P * N_R)


def fill_failed(values: np.ndarray, failed: np.ndarray) -> None:
    """A u_e column's values (N_E, COLUMNS), in place: each failed node copies the nearest answered
    node of the column (the lower one of two as near), or `FAILED_NODE` if none is answered."""
    ok = np.nonzero(~failed)[0]
    for i in np.nonzero(failed)[0]:
        values[i] = values[ok[np.argmin(np.abs(ok - i))]] if len(ok) else FAILED_NODE
