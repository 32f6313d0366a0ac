"""`solve_rows`: scalar `solve`'s answers for many starts at once, bit for bit, where they are
straight runs; the rest (class 2) left to `solve`.

Frame of `vistrack.policies.corner` (the solver frame; see `solver`). `solve_grid` answers the
same game with its own numerics (bisection instead of Brent's method, RK4 instead of solve_ivp),
so its answers differ from `solve`'s in the last bits and, near a tie, in the strategy. A policy
whose batched form must act exactly as its scalar form, which calls `solve` (the corner pursuer,
the tangent evader on the corner map), needs `solve`'s own answers. This module computes them
for every row whose optimal strategy is a straight run, with `solve`'s arithmetic replayed on
arrays: numpy's ufuncs where `solve` calls numpy (the same loops, row by row), libm through
`scalar_kernels` where it calls `math`, the 2x2 mirror as the same matrix products, the exact
visibility verdict of `visibility.first_loss` (compiled, `scalar_kernels.keeps_sight`) from the
same companion eigenvalues (numpy's stacked `eigvals` answers each matrix as a call of its own).

Rows: code STAR, TO_STAR, CLASS1 or HIDDEN (`grid`'s codes) with `solve`'s time and stage-1
target (canonical frame: after the mirror of a pursuer in L), or FALLBACK where `solve` must be
called: class 2 (after the class-1 and race candidates lose sight), a player inside the obstacle
(`solve` raises ValueError), or a quartic numpy cannot take. `tests/policies/test_corner_rows.py`
checks every answered row against `solve` (strategy, time and target equal).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vistrack.policies.corner import geometry as geo
from vistrack.policies.corner import scalar_kernels as sk
from vistrack.policies.corner.geometry import ANGLE_TOL, HALF_PI
from vistrack.policies.corner.grid import CLASS1, HIDDEN, STAR, TO_STAR

FALLBACK = -1
"""Row code: `solve` must answer this row (see the module docstring)."""
_COS_TOL, _SIN_TOL = math.cos(ANGLE_TOL), math.sin(ANGLE_TOL)


@dataclass(frozen=True)
class RowSolutions:
    """`solve`'s answers per row: code (N,) (STAR, TO_STAR, CLASS1, HIDDEN or FALLBACK), time (N,)
    (T*; nan where FALLBACK), target (N, 2) (`CornerSolution._target`: canonical frame), mirrored
    (N,) (`CornerSolution._mirror` is set: the pursuer is in L)."""

    code: np.ndarray
    time: np.ndarray
    target: np.ndarray
    mirrored: np.ndarray


def mirror_points(points: np.ndarray, wedge_angle: float) -> np.ndarray:
    """``geo.mirror_matrix(wedge_angle) @ q`` for each row q, with the same products as that call."""
    m = geo.mirror_matrix(wedge_angle)
    return np.matmul(m[None], np.asarray(points, dtype=np.float64)[:, :, None])[:, :, 0]


def solve_rows(pursuers: np.ndarray, evaders: np.ndarray, *, wedge_angle: float, v_p: float,
               v_e: float) -> RowSolutions:
    """`solve(pursuers[i], evaders[i], wedge_angle=..., v_p=..., v_e=...)` for each row i, where
    it is a straight run (module docstring); (N, 2) arrays in the solver frame."""
    p = np.asarray(pursuers, dtype=np.float64).reshape(-1, 2)
    e = np.asarray(evaders, dtype=np.float64).reshape(-1, 2)
    th, n = float(wedge_angle), len(p)
    code = np.full(n, FALLBACK, dtype=np.int64)
    time = np.full(n, np.nan)
    target = np.full((n, 2), np.nan)
    bad = geo.in_obstacle(p, th) | geo.in_obstacle(e, th)
    r_p, psi_p = geo.polar(p, th)
    star = ~bad & geo.in_star(r_p, psi_p, th)
    code[star], time[star], target[star] = STAR, math.inf, p[star]
    mirrored = ~bad & ~star & (psi_p > math.pi)
    rest = np.flatnonzero(~bad & ~star)
    pc, ec = p[rest].copy(), e[rest].copy()
    mir = mirrored[rest]
    if mir.any():
        pc[mir], ec[mir] = mirror_points(pc[mir], th), mirror_points(ec[mir], th)
    c, t, tg = _canonical(pc, ec, th, float(v_p), float(v_e))
    code[rest], time[rest], target[rest] = c, t, tg
    return RowSolutions(code, time, target, mirrored)


def _canonical(p0: np.ndarray, e0: np.ndarray, th: float, v_p: float, v_e: float):
    """`solver._solve_canonical` for pursuers in U, its straight answers only: (code, time, target)."""
    n = len(p0)
    code = np.full(n, FALLBACK, dtype=np.int64)
    time = np.full(n, np.nan)
    target = np.full((n, 2), np.nan)
    r_p, psi_p = geo.polar(p0, th)
    r_e, psi_e = geo.polar(e0, th)
    alpha_p = psi_p + math.pi - psi_e
    hidden = alpha_p < -ANGLE_TOL
    code[hidden], time[hidden], target[hidden] = HIDDEN, 0.0, p0[hidden]
    alpha_p = np.maximum(alpha_p, 0.0)
    q_star, d_star = geo.star_target(r_p, psi_p, th)
    at_o = ~hidden & (r_e == 0.0)
    code[at_o], time[at_o], target[at_o] = TO_STAR, 0.0, q_star[at_o]
    act = np.flatnonzero(~hidden & ~at_o)
    if len(act) == 0:
        return code, time, target
    rp, pp, re, pe, ap, p_act = r_p[act], psi_p[act], r_e[act], psi_e[act], alpha_p[act], p0[act]
    t_e = geo.corner_time(re, v_e)
    saturates = 2 * math.pi - th - pe < HALF_PI
    alpha_end = np.minimum(2 * math.pi - th - pe, HALF_PI)
    t_c = t_e * sk.msin(alpha_end)
    k = v_p * t_e
    a1 = geo.class1_alpha(rp, ap, k)
    caught = np.isfinite(a1) & (a1 < alpha_end)
    a1c = np.where(caught, a1, 0.0)
    foot1 = (rp * sk.mcos(a1c - ap))[:, None] * geo.unit(pp + a1c - ap)
    ds = d_star[act] / v_p
    won = ~caught & (ds <= t_c)
    bound = np.where(caught, t_e * sk.msin(a1c), np.where(won, math.inf, t_c))
    cand = np.where(caught, CLASS1, TO_STAR)
    tgt = np.where(caught[:, None], foot1, q_star[act])
    window = np.where(caught, bound, np.where(won, ds, t_c))
    ok, sure = _keeps(p_act, tgt, window, t_c, pe, re, v_p, v_e)
    # the race lost to O while the run to S* loses sight first: the run to l_f's foot
    delta = pe - HALF_PI - pp
    foot = ~ok & sure & (cand == TO_STAR) & ~saturates & np.isfinite(bound) & (delta > 0) & (delta <= HALF_PI)
    f = np.flatnonzero(foot)
    if len(f):
        f2 = (rp[f] * sk.mcos(delta[f]))[:, None] * geo.unit(pe[f] - HALF_PI)
        ok2, sure2 = _keeps(p_act[f], f2, window[f], t_c[f], pe[f], re[f], v_p, v_e)
        good = ok2 & sure2
        ok[f[good]], cand[f[good]], tgt[f[good]] = True, CLASS1, f2[good]
        sure[f[~sure2]] = False
    done = ok & sure
    code[act[done]], time[act[done]], target[act[done]] = cand[done], bound[done], tgt[done]
    return code, time, target


def _keeps(x: np.ndarray, target: np.ndarray, t1: np.ndarray, t_c: np.ndarray, psi_e: np.ndarray,
           r_e: np.ndarray, v_p: float, v_e: float) -> tuple[np.ndarray, np.ndarray]:
    """`class2.Game.keeps_sight(x, target, 0.0, t1)` per row: (verdict, sure); sure False where the
    quartic's companion matrix is not finite (numpy's eigvals would raise: `solve` decides)."""
    n = len(x)
    d = target - x
    length = np.hypot(d[:, 0], d[:, 1])
    with np.errstate(invalid="ignore", divide="ignore"):
        w = np.where((length > 0)[:, None], d * (v_p / length)[:, None], 0.0)
    t_move = length / v_p
    t_end = np.minimum(t1, t_c)  # run_loss checks up to min(t1, t_c)
    t0 = np.zeros(n)
    coeffs, h, moving = sk.quartics(x, w, t0, t_move, t_end, psi_e, r_e, float(v_e), _COS_TOL, _SIN_TOL)
    roots = np.full((n, 4), np.nan)
    lead = coeffs[:, 0]
    rows = np.flatnonzero(moving & (lead != 0) & np.isfinite(coeffs).all(axis=1))
    sure = np.ones(n, dtype=bool)
    if len(rows):
        comp = np.zeros((len(rows), 4, 4))
        with np.errstate(all="ignore"):
            comp[:, 0, :] = -coeffs[rows, 1:] / lead[rows, None]
        comp[:, 1, 0] = comp[:, 2, 1] = comp[:, 3, 2] = 1.0
        finite = np.isfinite(comp).all(axis=(1, 2))
        sure[rows[~finite]] = False
        rows, comp = rows[finite], comp[finite]
        if len(rows):
            try:
                with np.errstate(all="ignore"):
                    roots[rows] = np.linalg.eigvals(comp).real
            except np.linalg.LinAlgError:
                sure[rows] = False
    ok = sk.keeps_sight(x, w, t0, t_move, t_end, psi_e, r_e, float(v_e), h, moving, roots, ANGLE_TOL)
    return ok | (t1 <= 0.0), sure
