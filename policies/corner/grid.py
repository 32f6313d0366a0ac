"""`solve_grid`: the corner solver vectorised over many start configurations.

Same frame, same cases and same answers as `vistrack.policies.corner.solve` (see its module
docstring), computed with array arithmetic instead of scalar scipy calls:

* visibility along straight runs: decided exactly, all runs at once (`visibility`:
  the quartic's roots by batched companion eigenvalues, bisection; scalar `solve` uses the
  same predicate with numpy's polynomial roots and Brent's method);
* the stage-1 (switching time) equation: sign changes on a 384-point bracket grid, refined by
  bisection, every root kept (scalar: a 2001-point grid and Brent's method);
* stage 2 and its exit: fixed-step RK4 in scale-free variables and a three-round zoom over
  tangent exits (`grid_ride`; scalar: solve_ivp on the radius in physical time and a
  golden-section search over exits).

Cells where a player is inside the obstacle get strategy "obstacle", time nan, heading nan
(scalar `solve` raises ValueError there instead).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vistrack.policies.corner import geometry as geo
from vistrack.policies.corner import grid_ride as ride_grid
from vistrack.policies.corner import kernels
from vistrack.policies.corner import visibility as vis
from vistrack.policies.corner.class2 import CLASS2_MODES
from vistrack.policies.corner.geometry import ANGLE_TOL, STRATEGIES, validate_parameters

STAR, TO_STAR, CLASS1, CLASS2, HIDDEN, OBSTACLE = range(6)
_ROOT_GRID = 384
_FRAC = np.linspace(0.0, 1.0, _ROOT_GRID)
_BISECT_ITERS = 52


@dataclass(frozen=True)
class GridSolution:
    """Arrays over the N cells: time (s, inf = pursuer wins), code (index into STRATEGIES),
    heading ((N, 2) unit vectors), switch_time (class 2's T1, nan elsewhere), target ((N, 2)
    where the first full-speed straight run ends: the end of the class-1 or race run, class 2's
    junction on l_t reached at T1; the start itself for star and hidden cells; nan: obstacle)."""

    time: np.ndarray
    code: np.ndarray
    heading: np.ndarray
    switch_time: np.ndarray
    target: np.ndarray

    @property
    def strategy(self) -> np.ndarray:
        """Strategy names, an (N,) array of str."""
        return np.asarray(STRATEGIES)[self.code]


def _points(value: object, name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64)
    given = arr.shape
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ValueError(f"{name} must have shape (N, 2) or (2,), got {given}")
    geo.check_positions(arr, name)
    return arr


def _wedges(wedge_angle: float | np.ndarray, n: int) -> np.ndarray:
    """(n,) wedge angles from a number or an (n,) array; ValueError naming the first bad one."""
    if np.ndim(wedge_angle) == 0:
        validate_parameters(wedge_angle, 1.0, 1.0)  # type: ignore[arg-type]
        return np.full(n, float(wedge_angle))
    th = np.asarray(wedge_angle, dtype=np.float64)
    if th.shape != (n,):
        raise ValueError(f"wedge_angle must be a number or an ({n},) array (one per cell), got shape {th.shape}")
    bad = ~(np.isfinite(th) & (th > 0.0) & (th < np.pi))
    if bad.any():
        i = int(np.argmax(bad))
        raise ValueError(f"wedge_angle[{i}] must be in (0, pi) radians, got {th[i]!r}")
    return th


def solve_grid(pursuers: np.ndarray, evaders: np.ndarray, *, wedge_angle: float | np.ndarray, v_p: float = 1.0,
               v_e: float, class2: str = "exit") -> GridSolution:
    """Solve the corner game for N pursuer starts against N evader starts (or one evader).

    Args:
        pursuers: (N, 2) pursuer starts (or (2,)), solver frame.
        evaders: (N, 2) evader starts, or a single (2,) evader for all cells.
        wedge_angle: theta_o for every cell, or an (N,) array: cell i in the frame of wedge_angle[i]
            (the games of many corners in one call; each row's answer is the same as in a call of
            its own: every operation is row by row).
        v_p, v_e, class2: as for `solve`.
    """
    validate_parameters(1.0, v_p, v_e)
    if class2 not in CLASS2_MODES:
        raise ValueError(f"class2 must be one of {CLASS2_MODES}, got {class2!r}")
    p = _points(pursuers, "pursuers")
    e = _points(evaders, "evaders")
    if len(e) == 1 and len(p) > 1:
        e = np.broadcast_to(e, p.shape).copy()
    elif len(p) == 1 and len(e) > 1:
        p = np.broadcast_to(p, e.shape).copy()
    if len(p) != len(e):
        raise ValueError(f"pursuers ({len(p)}) and evaders ({len(e)}) must have the same length or one row")
    n = len(p)
    th = _wedges(wedge_angle, n)
    time = np.full(n, np.nan)
    code = np.full(n, OBSTACLE, dtype=np.int64)
    heading = np.full((n, 2), np.nan)
    switch = np.full(n, np.nan)
    ends = np.full((n, 2), np.nan)

    free = ~(geo.in_obstacle(p, th) | geo.in_obstacle(e, th))
    r_p, psi_p = geo.polar(p, th)
    star = free & geo.in_star(r_p, psi_p, th)
    code[star], time[star], ends[star] = STAR, np.inf, p[star]
    with np.errstate(invalid="ignore", divide="ignore"):
        heading[star] = np.where(r_p[star, None] > 0, -p[star] / r_p[star, None], 0.0)

    idx = np.nonzero(free & ~star)[0]
    mirrored = psi_p[idx] > np.pi
    mth = th[idx][mirrored]
    pc, ec = p[idx].copy(), e[idx].copy()
    pc[mirrored], ec[mirrored] = geo.mirror_rows(pc[mirrored], mth), geo.mirror_rows(ec[mirrored], mth)
    t_c, c_code, target, t1 = _solve_canonical(pc, ec, th[idx], float(v_p), float(v_e), class2)
    time[idx], code[idx], switch[idx] = t_c, c_code, t1
    d = target - pc
    norm = np.hypot(d[:, 0], d[:, 1])
    with np.errstate(invalid="ignore", divide="ignore"):
        h = np.where((norm > 0)[:, None] & (c_code != HIDDEN)[:, None], d / norm[:, None], 0.0)
    h[mirrored] = geo.mirror_rows(h[mirrored], mth)
    heading[idx] = h
    target[mirrored] = geo.mirror_rows(target[mirrored], mth)
    ends[idx] = target
    return GridSolution(time, code, heading, switch, ends)


def _keeps_sight(p0, target, t_end, psi_e, r_e, v_p, v_e):
    """Per row: whether the full-speed run p0 -> target (then holding) sees the disc on [0, t_end].

    t_end <= t_c. Every run here heads to a polar angle >= its start's, and a straight run's
    polar angle is monotone: if the start itself sees the disc at t_end, so does the whole run.
    """
    n = len(p0)
    ok = (t_end <= 0) | (vis.phi_batch(p0, t_end, psi_e, r_e, v_e) >= 0)
    hard = np.nonzero(~ok)[0]
    if len(hard):
        d = target[hard] - p0[hard]
        length = np.hypot(d[:, 0], d[:, 1])
        with np.errstate(invalid="ignore", divide="ignore"):
            w = np.where(length[:, None] > 0, d * (v_p / length)[:, None], 0.0)
        loss = vis.first_loss_batch(p0[hard], w, np.zeros(len(hard)), length / v_p, t_end[hard], psi_e[hard],
                                    r_e[hard], v_e)
        ok[hard] = np.isinf(loss)
    assert ok.shape == (n,)
    return ok


def _solve_canonical(p0, e0, th, v_p, v_e, class2="exit"):
    """The canonical games (pursuer in U), row i in the frame of wedge th[i]."""
    n = len(p0)
    time = np.zeros(n)
    code = np.full(n, HIDDEN, dtype=np.int64)
    target = p0.copy()
    t1_out = np.full(n, np.nan)
    r_p, psi_p = geo.polar(p0, th)
    r_e, psi_e = geo.polar(e0, th)
    alpha_p = psi_p + np.pi - psi_e
    visible = alpha_p >= -ANGLE_TOL
    alpha_p = np.maximum(alpha_p, 0.0)
    q_star, d_star = geo.star_target(r_p, psi_p, th)
    at_corner = visible & (r_e == 0.0)
    code[at_corner], target[at_corner] = TO_STAR, q_star[at_corner]
    act = np.nonzero(visible & (r_e > 0.0))[0]
    if len(act) == 0:
        return time, code, target, t1_out
    rp, pp, re, pe, ap, wa = r_p[act], psi_p[act], r_e[act], psi_e[act], alpha_p[act], th[act]
    t_e = geo.corner_time(re, v_e)
    k = v_p * t_e
    alpha_end = np.minimum(2 * np.pi - wa - pe, geo.HALF_PI)
    t_c = t_e * np.sin(alpha_end)
    a1 = geo.class1_alpha(rp, ap, k)
    caught = np.isfinite(a1) & (a1 < alpha_end)
    a1s = np.where(caught, a1, 0.0)
    foot = (rp * np.cos(a1s - ap))[:, None] * geo.unit(pp + a1s - ap)
    won = ~caught & (d_star[act] / v_p <= t_c)
    bound = np.where(caught, t_e * np.sin(a1s), np.where(won, np.inf, t_c))
    cand = np.where(caught, CLASS1, TO_STAR)
    tgt = np.where(caught[:, None], foot, q_star[act])
    window = np.where(caught, bound, np.where(won, d_star[act] / v_p, t_c))
    p_act = p0[act]
    ok = _keeps_sight(p_act, tgt, window, pe, re, v_p, v_e)

    to_o = 2 * np.pi - wa - pe >= geo.HALF_PI  # the disc reaches O before the far edge
    lost = ~ok & ~caught & ~won & to_o  # race lost to O, the run to S* loses sight first: l_f's foot
    delta = pe - geo.HALF_PI - pp
    try_foot = np.nonzero(lost & (delta > 0) & (delta <= geo.HALF_PI))[0]
    if len(try_foot):
        f2 = (rp[try_foot] * np.cos(delta[try_foot]))[:, None] * geo.unit(pe[try_foot] - geo.HALF_PI)
        ok2 = _keeps_sight(p_act[try_foot], f2, window[try_foot], pe[try_foot], re[try_foot], v_p, v_e)
        sel = try_foot[ok2]
        ok[sel], cand[sel], tgt[sel] = True, CLASS1, f2[ok2]

    time[act[ok]], code[act[ok]], target[act[ok]] = bound[ok], cand[ok], tgt[ok]
    rest = np.nonzero(~ok)[0]
    if len(rest):
        tt, tg, t1 = _class2(p_act[rest], rp[rest], pp[rest], re[rest], pe[rest], ap[rest], k[rest],
                             alpha_end[rest], v_p, v_e, wa[rest], class2)
        cells = act[rest]
        found = np.isfinite(t1)
        if not found.all():
            bad = cells[~found][0]
            raise RuntimeError(f"no feasible corner strategy found for pursuer {p0[bad].tolist()} evader "
                               f"{e0[bad].tolist()} wedge_angle={th[bad]} v_p={v_p} v_e={v_e}")
        time[cells], code[cells], target[cells], t1_out[cells] = tt, CLASS2, tg, t1
    return time, code, target, t1_out


def _subset(records, rows: np.ndarray):
    """The ride records of `rows`, renumbered 0..len(rows)-1."""
    r, a, b = records
    new = np.full(int(r.max(initial=-1)) + 1, -1)
    new[rows] = np.arange(len(rows))
    keep = new[r] >= 0
    return new[r[keep]], a[keep], b[keep]


def _class2(p0, rp, pp, re, pe, ap, k, alpha_end, v_p, v_e, th, class2="exit"):
    """Best feasible class-2 candidate per row: (total time, stage-1 target, T1; nan T1 if none).

    "exit": the best total over every root, each with its best exit; "paper": the largest
    feasible T1, riding l_t to the end."""
    n = len(p0)
    lam = k / rp
    lo, hi = ap + 1e-12, alpha_end - 1e-12
    # sign changes of the residual on a _ROOT_GRID-point grid, each bisected (compiled, row by row)
    row, alpha1 = kernels.junction_roots(lo, hi, np.ascontiguousarray(ap), lam, _FRAC, _BISECT_ITERS)
    # Collinear start (alpha_p = 0): the pursuer is already on l_t; its start is a junction (T1 = 0)
    # when it can match l_t's initial angular speed (see class2.junction_roots).
    on_line = np.nonzero((ap <= ANGLE_TOL) & (lam >= 1.0))[0]
    row, alpha1 = np.concatenate([row, on_line]), np.concatenate([alpha1, ap[on_line]])
    t_e = geo.corner_time(re[row], v_e)
    t1 = t_e * np.sin(alpha1)
    a_pt = geo.junction_point(rp[row], pp[row], alpha1, ap[row])
    feas = _keeps_sight(p0[row], a_pt, t1, pe[row], re[row], v_p, v_e)
    rho = np.hypot(a_pt[:, 0], a_pt[:, 1])
    alpha_sat = 2 * np.pi - th[row] - pe[row]
    end, records = ride_grid.ride(alpha1, rho / k[row], alpha_sat)
    total = np.where(np.isnan(end), np.inf, end * t_e)
    finite = np.nonzero(feas & np.isfinite(total))[0]
    if class2 == "exit":
        total[finite] = ride_grid.best_exit(alpha1[finite], np.arcsin(end[finite]),
                                            _subset(records, finite), k[row][finite], t_e[finite],
                                            pe[row][finite], re[row][finite], alpha_sat[finite], v_p, v_e,
                                            th[row][finite])
    total = np.where(feas, total, -np.inf)
    key = total if class2 == "exit" else np.where(feas, t1, -np.inf)
    best_key = np.full(n, -np.inf)
    np.maximum.at(best_key, row, key)
    is_best = feas & (key == best_key[row])
    best_time = np.full(n, -np.inf)
    best_time[row[is_best]] = total[is_best]
    out_t1 = np.full(n, np.nan)
    out_target = np.zeros((n, 2))
    out_t1[row[is_best]] = t1[is_best]
    out_target[row[is_best]] = a_pt[is_best]
    return best_time, out_target, out_t1
