"""A tabulated corner game: the solver's answers cached on a scale-free grid, for fast lookups.

Why: `solve_grid` does ~400k cells/s on large batches, but one call costs 0.1-20 ms whatever
its size (fixed-length root searches and the stage-2 ride), so a policy that needs T* and the
heading at a few corners every step cannot call it per decision within the 1 ms budget.

What is cached: the corner game (solver frame of `vistrack.policies.corner`) is invariant
under scaling (T*(s p, s e) = s T*(p, e), same heading) and under the mirror across the
wedge's bisector, which maps the lower region L onto the upper region U. So for one wedge
angle theta_o and one speed ratio a = v_e / v_p the whole game is a function of three numbers,
the canonical pursuer in U:

    u_e = (psi_p + pi - psi_e) / (psi_p + pi),  u_p = psi_p / (pi - theta_o),  l = ln(r_p / r_e),

(u_e is the share of the turn the disc's far tangent has left before the evader hides: the
hidden boundary is the grid face u_e = 0, so T* -> 0 there is never interpolated across)

tabulated by ONE `solve_grid` call on a regular grid (`N_E` x `N_P` x `N_R` nodes,
l in [ln(1/32), ln 32]; beyond that range l is clamped). Each node stores the inverse
normalised time q = R_e / (v_e T*) (0 for T* = inf; capped at `Q_MAX`) and the unit heading. A query interpolates q and the heading trilinearly (the heading then
re-normalised) and returns T = R_e / (v_e q) (inf for q = 0).

Exact, not interpolated: a pursuer in S* (or at O) gets T = inf and the heading towards O
(the solver's convention); a hidden evader (psi_e > psi_p + pi for the canonical pursuer)
gets T = 0 and a zero heading; an evader at O gets T = 0.

Accuracy (against `solve_grid` at random configurations, tests/policies/test_corner_table.py):
interpolation smooths the jumps of T* (the race lost or won, class 2 turning into a win)
over one grid cell; elsewhere T is within a few per cent. Use it where an approximate T* is
good enough (the pursuit fields' weights and headings), never for the corner pursuer's
guarantee, which calls the exact solver.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from vistrack.policies.corner import STRATEGIES, solve_grid

N_E, N_P, N_R = 49, 33, 41
L_MIN, L_MAX = math.log(1 / 32), math.log(32.0)
Q_MAX = 1e3  # inverse normalised time stored where the evader is hidden (T -> 0 there)
_CACHE_SIZE = 128
_U_EPS = 1e-9  # keeps grid nodes off the obstacle's edges by roundoff
_STAR, _HIDDEN, _OBSTACLE = (STRATEGIES.index(s) for s in ("star", "hidden", "obstacle"))


@dataclass(frozen=True, eq=False)
class CornerTable:
    """The corner game of one wedge angle and speed ratio on the scale-free grid.

    Attributes:
        wedge_angle: theta_o in rad.
        ratio: a = v_e / v_p.
        values: (N_E * N_P * N_R, 3) per node (C order over u_e, u_p, l): q and the canonical
            unit heading.
    """

    wedge_angle: float
    ratio: float
    values: np.ndarray

    @classmethod
    def build(cls, wedge_angle: float, ratio: float) -> CornerTable:
        """Tabulate with one `solve_grid` call (~66k cells, ~0.2 s)."""
        th = float(wedge_angle)
        up = np.linspace(_U_EPS, 1 - _U_EPS, N_P) * (math.pi - th)
        ue = np.linspace(_U_EPS, 1 - _U_EPS, N_E)
        rr = np.exp(np.linspace(L_MIN, L_MAX, N_R))
        fe, pp, r = np.meshgrid(ue, up, rr, indexing="ij")
        pe = pp + math.pi - fe * (pp + math.pi)  # psi_e from the turn left, u_e
        pe = np.minimum(pe, 2 * math.pi - th - _U_EPS)  # beyond the far edge: the edge itself
        e = np.stack([np.cos(pe), np.sin(pe)], axis=-1).reshape(-1, 2)
        p = (r[..., None] * np.stack([np.cos(pp), np.sin(pp)], axis=-1)).reshape(-1, 2)
        sol = solve_grid(p, e, wedge_angle=th, v_p=1.0, v_e=float(ratio))
        with np.errstate(divide="ignore"):
            q = np.where(np.isinf(sol.time), 0.0, 1.0 / (float(ratio) * sol.time))
        q = np.where((sol.code == _HIDDEN) | (sol.code == _OBSTACLE) | (q > Q_MAX), Q_MAX, q)
        heading = np.nan_to_num(sol.heading)
        values = np.concatenate([q.reshape(-1, 1), heading], axis=1)
        return cls(th, float(ratio), values)

    def query(self, pursuers: np.ndarray, evaders: np.ndarray, *, v_e: float) -> tuple[np.ndarray, np.ndarray]:
        """Approximate (T*, heading) for (K, 2) pursuers against (K, 2) evaders, solver frame.

        Args:
            pursuers, evaders: positions in the solver frame of this table's wedge; both
                in free space (points inside the obstacle get T = 0).
            v_e: the evader's speed (v_p = v_e / ratio is implied).

        Returns:
            time (K,) in s and heading (K, 2) unit vectors (zero where T = 0).
        """
        th = self.wedge_angle
        p = np.asarray(pursuers, dtype=np.float64).reshape(-1, 2)
        e = np.asarray(evaders, dtype=np.float64).reshape(-1, 2)
        c, s = math.cos(th), math.sin(th)
        mirror = np.array([[c, -s], [-s, -c]])  # reflection across the bisector pi - theta/2
        psi_p = np.mod(np.arctan2(p[:, 1], p[:, 0]), 2 * math.pi)
        low = psi_p > math.pi
        pc = np.where(low[:, None], p @ mirror.T, p)
        ec = np.where(low[:, None], e @ mirror.T, e)
        r_p, r_e = np.hypot(*pc.T), np.hypot(*ec.T)
        psi_p = np.mod(np.arctan2(pc[:, 1], pc[:, 0]), 2 * math.pi)
        psi_e = np.mod(np.arctan2(ec[:, 1], ec[:, 0]), 2 * math.pi)
        psi_e = np.where(2 * math.pi - psi_e < 1e-12, 0.0, psi_e)
        top = 2 * math.pi - th
        star = (r_p == 0.0) | ((psi_p >= math.pi - th - 1e-12) & (psi_p <= math.pi + 1e-12))
        hidden = ~star & ((psi_e > psi_p + math.pi) | (r_e == 0.0) | (psi_e > top + 1e-12)
                          | (psi_p > top + 1e-12))
        with np.errstate(divide="ignore", invalid="ignore"):
            fe = np.clip((psi_p + math.pi - psi_e) / (psi_p + math.pi), 0.0, 1.0) * (N_E - 1)
            fp = np.clip(psi_p / (math.pi - th), 0.0, 1.0) * (N_P - 1)
            fr = (np.clip(np.log(r_p / r_e), L_MIN, L_MAX) - L_MIN) / (L_MAX - L_MIN) * (N_R - 1)
        fr = np.nan_to_num(fr)
        v = _trilinear(self.values, fe, fp, fr)
        q, h = v[:, 0], v[:, 1:]
        n = np.hypot(*h.T)
        h = np.where((n > 1e-12)[:, None], h / np.where(n > 1e-12, n, 1.0)[:, None], 0.0)
        with np.errstate(divide="ignore"):
            time = np.where(q <= 0.0, np.inf, r_e / (v_e * np.maximum(q, 1e-300)))
        with np.errstate(invalid="ignore", divide="ignore"):
            to_o = np.where((r_p > 0)[:, None], -pc / r_p[:, None], 0.0)
        time = np.where(star, np.inf, np.where(hidden, 0.0, time))
        h = np.where(star[:, None], to_o, np.where(hidden[:, None], 0.0, h))
        h = np.where(low[:, None], h @ mirror.T, h)
        return time, h


_OFFSETS = np.array([(di * N_P + dj) * N_R + dk for di in (0, 1) for dj in (0, 1) for dk in (0, 1)])
_BITS = np.array([(di, dj, dk) for di in (0, 1) for dj in (0, 1) for dk in (0, 1)], dtype=np.float64)


def _trilinear(values: np.ndarray, fe: np.ndarray, fp: np.ndarray, fr: np.ndarray) -> np.ndarray:
    """Trilinear interpolation of the flat (N_E*N_P*N_R, C) node values at fractional indices."""
    f = np.stack([fe, fp, fr], axis=1)
    i0 = np.minimum(f.astype(np.int64), np.array([N_E - 2, N_P - 2, N_R - 2]))
    t = f - i0
    base = (i0[:, 0] * N_P + i0[:, 1]) * N_R + i0[:, 2]
    w = np.prod(np.where(_BITS[None] > 0, t[:, None, :], 1.0 - t[:, None, :]), axis=2)  # (K, 8)
    return np.einsum("kc,kcv->kv", w, values[base[:, None] + _OFFSETS[None]])


_TABLES: OrderedDict[tuple[float, float], CornerTable] = OrderedDict()


def table(wedge_angle: float, ratio: float) -> CornerTable:
    """The (cached, built on first use) table for one wedge angle and speed ratio."""
    key = (float(wedge_angle), float(ratio))
    t = _TABLES.get(key)
    if t is None:
        t = CornerTable.build(*key)
        _TABLES[key] = t
        while len(_TABLES) > _CACHE_SIZE:
            _TABLES.popitem(last=False)
    else:
        _TABLES.move_to_end(key)
    return t
