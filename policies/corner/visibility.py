"""Exact line of sight along straight pursuer runs in the corner game (no sampling).

Canonical frame of `vistrack.policies.corner.geometry` (pursuer in U, the evader's disc
sweeping counter-clockwise). A *run* leaves x at time t0 with constant velocity w, moves for
t_move seconds (``inf``: it never stops) and then holds its position. Every function here
decides on [t0, t1] with t1 <= t_c (the time the sweep reaches S*'s ray, or T_e = R_e / v_e
when it never does): on that interval the constraint is the uncapped one.

The constraint, in sine form. With D = psi_p + pi - psi_e (how far the disc's far tangent l_t
may still turn before it reaches the pursuer), D' = D + ANGLE_TOL and alpha = asin(v_e t / R_e),
the pursuer sees the whole disc iff alpha <= D', i.e. iff

    phi(t) = |p| (sin(min(D', pi/2)) - v_e t / R_e) >= 0.

phi is continuous (at D' = pi/2 both branches are |p| (1 - v_e t / R_e)), so its sign is the
verdict and it can be root-bracketed. On the branch D' <= pi/2, |p| sin D' = A(t) is *linear*
along a run, A = (p x e^) cos(tol) - (p . e^) sin(tol) with e^ the evader's direction, so phi
changes sign only at real roots of the quartic A^2 - (v_e t / R_e)^2 |p|^2 (on the other
branch only at T_e, the end of every interval). The quartic's roots (companion eigenvalues)
split the run into pieces on which the verdict is constant; the verdict is evaluated at every
root and between them, and the first change is refined to machine precision (bisection in
`first_loss_batch`, Brent's method in `first_loss`). A loss of sight of any duration longer
than the roots' rounding is seen, however short, which sampling cannot promise.

At T_e itself v_e t / R_e is taken as exactly 1 (compared as times, t >= R_e / v_e, never
by the rounded ratio): the limit from the left, which is the constraint's value there.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.linalg import _umath_linalg
from scipy.optimize import brentq

from vistrack.policies.corner.geometry import ANGLE_TOL, HALF_PI, TWO_PI, canonical_angle

_COS_TOL, _SIN_TOL = math.cos(ANGLE_TOL), math.sin(ANGLE_TOL)
_BISECT_ITERS = 64


def _quartic(x, wh, t0, h, ex, ey, k):
    """Coefficients (highest first) of A^2 - (k t)^2 |p|^2 in sigma in [0, 1], t = t0 + h sigma,
    p = x + wh sigma (works on floats and on arrays alike)."""
    xx, xy = x
    wx, wy = wh
    a0 = (xx * ey - xy * ex) * _COS_TOL - (xx * ex + xy * ey) * _SIN_TOL
    a1 = (wx * ey - wy * ex) * _COS_TOL - (wx * ex + wy * ey) * _SIN_TOL
    b0, b1 = k * t0, k * h
    q0, q1, q2 = xx * xx + xy * xy, 2.0 * (xx * wx + xy * wy), wx * wx + wy * wy
    bb0, bb1, bb2 = b0 * b0, 2.0 * b0 * b1, b1 * b1
    return (-bb2 * q2, -(bb1 * q2 + bb2 * q1), a1 * a1 - (bb0 * q2 + bb1 * q1 + bb2 * q0),
            2.0 * a0 * a1 - (bb0 * q1 + bb1 * q0), a0 * a0 - bb0 * q0)


# ----------------------------------------------------------------------------- batch (arrays)

def phi_batch(p: np.ndarray, t: np.ndarray, psi_e: np.ndarray, r_e: np.ndarray, v_e: float) -> np.ndarray:
    """phi (module docstring) of (..., 2) points p at times t (>= 0 means the disc is visible)."""
    d = canonical_angle(p) + np.pi - psi_e + ANGLE_TOL
    kt = np.where(t >= r_e / v_e, 1.0, np.minimum(v_e * t / r_e, 1.0))
    return np.hypot(p[..., 0], p[..., 1]) * (np.sin(np.minimum(d, HALF_PI)) - kt)


def _batched_roots(coeffs: np.ndarray) -> np.ndarray:
    """Real parts of the 4 complex roots of each row's quartic (coeffs (m, 5), leading != 0)."""
    m = len(coeffs)
    scaled = coeffs[:, 1:] / coeffs[:, :1]
    comp = np.zeros((m, 4, 4))
    comp[:, 0, :] = -scaled
    comp[:, 1, 0] = comp[:, 2, 1] = comp[:, 3, 2] = 1.0
    with np.errstate(all="ignore"):
        roots = np.linalg.eigvals(comp) if m else np.zeros((0, 4), dtype=complex)
    return np.nan_to_num(roots.real, nan=0.5, posinf=2.0, neginf=-1.0)


def first_loss_batch(x: np.ndarray, w: np.ndarray, t0: np.ndarray, t_move: np.ndarray, t1: np.ndarray,
                     psi_e: np.ndarray, r_e: np.ndarray, v_e: float) -> np.ndarray:
    """First time on [t0, t1] at which each run loses the disc (``inf``: it never does).

    Args:
        x: (N, 2) start points (canonical frame) at times t0 (N,).
        w: (N, 2) velocities; each run moves for t_move (N,) seconds (``inf`` allowed), then holds.
        t1: (N,) end of the checked interval, <= t_c of the row's game.
        psi_e, r_e: (N,) the evader's polar angle and radius; v_e its speed.

    Returns:
        (N,) the tracking time of each run: the last time it still sees the disc, t0 if it does
        not see it at t0, ``inf`` if it sees it on the whole of [t0, t1].
    """
    n = len(x)
    out = np.full(n, np.inf)
    if n == 0:
        return out
    t_end = np.minimum(t1, t0 + t_move)
    h = np.maximum(t_end - t0, 0.0)
    k = v_e / r_e
    ex, ey = np.cos(psi_e), np.sin(psi_e)
    moving = np.nonzero((h > 0) & (np.hypot(w[:, 0], w[:, 1]) > 0))[0]
    if len(moving):
        out[moving] = _moving_loss(x[moving], w[moving], t0[moving], h[moving], ex[moving], ey[moving],
                                   k[moving], psi_e[moving], r_e[moving], v_e)
    # at rest after arriving: phi decreases linearly in t; the loss is at its root
    still = np.nonzero(np.isinf(out) & (t1 > t_end))[0]
    if len(still):
        stay = np.where(np.isfinite(t_move[still]), t_move[still], 0.0)
        q = x[still] + w[still] * stay[:, None]
        d = canonical_angle(q) + np.pi - psi_e[still] + ANGLE_TOL
        deadline = np.where(d < 0, -np.inf, np.sin(np.minimum(d, HALF_PI)) / k[still])
        deadline = np.where(d >= HALF_PI, np.inf, deadline)  # alive until T_e, the interval's end
        lost = deadline < t1[still]
        out[still[lost]] = np.maximum(deadline[lost], t_end[still[lost]])
    return out


def _moving_loss(x, w, t0, h, ex, ey, k, psi_e, r_e, v_e):
    from vistrack.policies.corner import kernels

    m = len(x)
    wh = w * h[:, None]
    coeffs = np.stack(_quartic((x[:, 0], x[:, 1]), (wh[:, 0], wh[:, 1]), t0, h, ex, ey, k), axis=1)
    roots = np.clip(_batched_roots(coeffs), 0.0, 1.0)
    knots = np.sort(np.concatenate([np.zeros((m, 1)), roots, np.ones((m, 1))], axis=1), axis=1)
    return kernels.moving_loss(np.ascontiguousarray(x), wh, np.ascontiguousarray(t0), np.ascontiguousarray(h),
                               np.ascontiguousarray(psi_e), np.ascontiguousarray(r_e), float(v_e), knots,
                               ANGLE_TOL, _BISECT_ITERS)


def star_entry_batch(x: np.ndarray, w: np.ndarray, wedge_angle: float | np.ndarray) -> np.ndarray:
    """Seconds until each run x + w s (s >= 0) first meets S*'s near ray (polar angle pi - theta_o,
    wedge_angle a number or one per run) or O; ``inf`` if never."""
    ux, uy = np.cos(np.pi - wedge_angle), np.sin(np.pi - wedge_angle)
    cx = x[:, 0] * uy - x[:, 1] * ux
    cw = w[:, 0] * uy - w[:, 1] * ux
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(cw != 0, -cx / cw, np.inf)
    hit = x + w * np.where(np.isfinite(s), s, 0.0)[:, None]
    on_ray = hit[:, 0] * ux + hit[:, 1] * uy >= 0
    start_on = (cx == 0) & (x[:, 0] * ux + x[:, 1] * uy >= 0)
    return np.where(start_on, 0.0, np.where((s >= 0) & on_ray, s, np.inf))


# ----------------------------------------------------------------------------- scalar (floats)

def phi(p: tuple[float, float], t: float, psi_e: float, r_e: float, v_e: float) -> float:
    """Scalar `phi_batch`."""
    r = math.hypot(p[0], p[1])
    psi = math.pi if r < 1e-12 else math.atan2(p[1], p[0])
    if psi < -HALF_PI:
        psi += TWO_PI
    d = psi + math.pi - psi_e + ANGLE_TOL
    kt = 1.0 if t >= r_e / v_e else min(v_e * t / r_e, 1.0)
    return r * (math.sin(min(d, HALF_PI)) - kt)


def first_loss(x: np.ndarray, w: np.ndarray, t0: float, t_move: float, t1: float, psi_e: float, r_e: float,
               v_e: float) -> float:
    """Scalar `first_loss_batch` for one run (x, w 2-vectors; the other arguments floats)."""
    t0, t_move, t1 = float(t0), float(t_move), float(t1)
    psi_e, r_e, v_e = float(psi_e), float(r_e), float(v_e)
    t_end = min(t1, t0 + t_move)
    h = max(t_end - t0, 0.0)
    xx, xy = float(x[0]), float(x[1])
    wx, wy = float(w[0]), float(w[1])
    if h > 0 and (wx != 0 or wy != 0):
        loss = _moving_loss_scalar(xx, xy, wx * h, wy * h, t0, h, psi_e, r_e, v_e)
        if math.isfinite(loss):
            return loss
    if t1 > t_end:
        stay = t_move if math.isfinite(t_move) else 0.0
        q = (xx + wx * stay, xy + wy * stay)
        r = math.hypot(*q)
        psi = math.pi if r < 1e-12 else math.atan2(q[1], q[0])
        if psi < -HALF_PI:
            psi += TWO_PI
        d = psi + math.pi - psi_e + ANGLE_TOL
        if d < 0:
            return t_end
        if d < HALF_PI:
            deadline = math.sin(d) * r_e / v_e
            if deadline < t1:
                return max(deadline, t_end)
    return math.inf


def _moving_loss_scalar(xx, xy, whx, why, t0, h, psi_e, r_e, v_e) -> float:
    k = v_e / r_e
    coeffs = _quartic((xx, xy), (whx, why), t0, h, math.cos(psi_e), math.sin(psi_e), k)
    knots = sorted([0.0, 1.0] + _roots_in_unit(coeffs))

    def f(s: float) -> float:
        return phi((xx + whx * s, xy + why * s), t0 + h * s, psi_e, r_e, v_e)

    prev = None
    for j, s in enumerate(knots):
        pts = [s] if j == 0 else [0.5 * (knots[j - 1] + s), s]
        for q in pts:
            if f(q) < 0:
                if prev is None:
                    return t0
                lo = brentq(f, prev, q, xtol=1e-16, rtol=4 * np.finfo(float).eps)
                step = 1e-16
                while f(lo) < 0:  # keep the returned time on the visible side of the root
                    lo = max(prev, lo - step)
                    step *= 4.0
                return t0 + h * lo
            prev = q
    return math.inf


def _roots_in_unit(coeffs: tuple[float, ...]) -> list[float]:
    """Real parts of a quartic's roots clipped to [0, 1] (companion eigenvalues; none if degenerate)."""
    lead = coeffs[0]
    if lead == 0 or not all(math.isfinite(c) for c in coeffs):
        return []
    comp = np.zeros((4, 4))
    comp[0] = [-c / lead for c in coeffs[1:]]
    comp[1, 0] = comp[2, 1] = comp[3, 2] = 1.0
    return [min(max(float(r), 0.0), 1.0) for r in _eigvals(comp).real if math.isfinite(r)]


def _eigvals(comp: np.ndarray) -> np.ndarray:
    """`np.linalg.eigvals` of one real 4x4 matrix: the same LAPACK call (numpy's gufunc) under the
    same error state (non-convergence raises LinAlgError), without the wrapper's checks, which
    cost more than the eigenvalues of a 4x4 (`first_loss` asks for them a thousand times a solve)."""
    if not np.isfinite(comp).all():
        raise np.linalg.LinAlgError("Array must not contain infs or NaNs")
    with np.errstate(call=_no_convergence, invalid="call", over="ignore", divide="ignore", under="ignore"):
        return _umath_linalg.eigvals(comp, signature="d->D")


def _no_convergence(err: object, flag: object) -> None:
    raise np.linalg.LinAlgError("Eigenvalues did not converge")


def star_entry(x: np.ndarray, w: np.ndarray, wedge_angle: float) -> float:
    """Scalar `star_entry_batch`."""
    ux, uy = math.cos(math.pi - wedge_angle), math.sin(math.pi - wedge_angle)
    xx, xy, wx, wy = float(x[0]), float(x[1]), float(w[0]), float(w[1])
    cx, cw = xx * uy - xy * ux, wx * uy - wy * ux
    if cx == 0 and xx * ux + xy * uy >= 0:
        return 0.0
    if cw == 0:
        return math.inf
    s = -cx / cw
    on_ray = (xx + wx * s) * ux + (xy + wy * s) * uy >= 0
    return s if s >= 0 and on_ray else math.inf


__all__ = ["first_loss", "first_loss_batch", "phi", "phi_batch", "star_entry", "star_entry_batch"]
