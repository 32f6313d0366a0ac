"""Compiled kernels that replay the *scalar* solver's float arithmetic row by row (numba).

`vistrack.policies.corner.kernels` holds the kernels of `solve_grid`, which answer as the numpy
forms do. These answer as scalar `solve` does (its `visibility.first_loss` and the `math`
functions of `solver._solve_canonical`): Python floats are IEEE doubles and numba calls the same
libm for ``math.sin``, ``math.cos``, ``math.asin`` and ``math.atan2`` (numpy's own SIMD versions
of some of them differ from libm in the last bit, which is why `solve_rows` needs these). The one
function that differs is ``math.hypot``: CPython computes it itself, numba with libm's ``hypot``
(at most one unit in the last place apart); in `keeps_sight` it enters only the verdict's
factor ``r`` (its sign never depends on it) and the test ``r < 1e-12`` of a point at O.

Canonical frame and variables of `vistrack.policies.corner.geometry` and `visibility`. Kernels
compile once per machine (``cache=True``); `tests/policies/test_corner_rows.py` checks them
against the scalar functions.
"""

from __future__ import annotations

import math

import numba
import numpy as np

_HALF_PI = 0.5 * math.pi
_TWO_PI = 2.0 * math.pi


@numba.vectorize(["float64(float64)"], cache=True)
def msin(x):  # pragma: no cover - compiled
    """``math.sin`` (libm) as a ufunc."""
    return math.sin(x)


@numba.vectorize(["float64(float64)"], cache=True)
def mcos(x):  # pragma: no cover - compiled
    """``math.cos`` (libm) as a ufunc."""
    return math.cos(x)


@numba.njit(cache=True)
def quartics(x, w, t0, t_move, t1, psi_e, r_e, v_e, cos_tol, sin_tol):  # pragma: no cover - compiled
    """Per run, `visibility.first_loss`'s moving piece before the roots: (coefficients (N, 5) of
    `visibility._quartic`, highest first; h (N,), the moving time; moving (N,) bool)."""
    n = len(x)
    coeffs = np.zeros((n, 5))
    h_out = np.zeros(n)
    moving = np.zeros(n, dtype=np.bool_)
    for i in range(n):
        t_end = min(t1[i], t0[i] + t_move[i])
        h = max(t_end - t0[i], 0.0)
        h_out[i] = h
        wx, wy = w[i, 0], w[i, 1]
        if not (h > 0 and (wx != 0 or wy != 0)):
            continue
        moving[i] = True
        xx, xy = x[i, 0], x[i, 1]
        whx, why = wx * h, wy * h
        k = v_e / r_e[i]
        ex, ey = math.cos(psi_e[i]), math.sin(psi_e[i])
        a0 = (xx * ey - xy * ex) * cos_tol - (xx * ex + xy * ey) * sin_tol
        a1 = (whx * ey - why * ex) * cos_tol - (whx * ex + why * ey) * sin_tol
        b0, b1 = k * t0[i], k * h
        q0, q1, q2 = xx * xx + xy * xy, 2.0 * (xx * whx + xy * why), whx * whx + why * why
        bb0, bb1, bb2 = b0 * b0, 2.0 * b0 * b1, b1 * b1
        coeffs[i, 0] = -bb2 * q2
        coeffs[i, 1] = -(bb1 * q2 + bb2 * q1)
        coeffs[i, 2] = a1 * a1 - (bb0 * q2 + bb1 * q1 + bb2 * q0)
        coeffs[i, 3] = 2.0 * a0 * a1 - (bb0 * q1 + bb1 * q0)
        coeffs[i, 4] = a0 * a0 - bb0 * q0
    return coeffs, h_out, moving


@numba.njit(cache=True, inline="always")
def _phi(px, py, t, psi_e, r_e, v_e, tol):  # pragma: no cover - compiled
    """`visibility.phi` of one point (scalar form: O counts as psi = pi)."""
    r = math.hypot(px, py)
    psi = math.pi if r < 1e-12 else math.atan2(py, px)
    if psi < -_HALF_PI:
        psi += _TWO_PI
    d = psi + math.pi - psi_e + tol
    kt = 1.0 if t >= r_e / v_e else min(v_e * t / r_e, 1.0)
    return r * (math.sin(min(d, _HALF_PI)) - kt)


@numba.njit(cache=True)
def keeps_sight(x, w, t0, t_move, t1, psi_e, r_e, v_e, h, moving, roots, tol):  # pragma: no cover - compiled
    """Per run: whether scalar `visibility.first_loss` returns ``inf`` (the run sees the disc on
    the whole of [t0, t1]). `roots` (N, 4): the real parts of the quartic's companion eigenvalues
    (nan: none, as `visibility._roots_in_unit` leaves out the non-finite ones)."""
    n = len(x)
    out = np.ones(n, dtype=np.bool_)
    knots = np.empty(6)
    for i in range(n):
        xx, xy, wx, wy = x[i, 0], x[i, 1], w[i, 0], w[i, 1]
        if moving[i]:
            nk = 2
            knots[0], knots[1] = 0.0, 1.0
            for j in range(4):
                r = roots[i, j]
                if math.isfinite(r):
                    knots[nk] = min(max(r, 0.0), 1.0)
                    nk += 1
            for a in range(1, nk):  # insertion sort (sorted() of at most 6 floats)
                v, b = knots[a], a - 1
                while b >= 0 and knots[b] > v:
                    knots[b + 1] = knots[b]
                    b -= 1
                knots[b + 1] = v
            whx, why, hh = wx * h[i], wy * h[i], h[i]
            lost = False
            for j in range(2 * nk - 1):
                s = knots[j // 2] if j % 2 == 0 else 0.5 * (knots[j // 2] + knots[j // 2 + 1])
                if _phi(xx + whx * s, xy + why * s, t0[i] + hh * s, psi_e[i], r_e[i], v_e, tol) < 0:
                    lost = True
                    break
            if lost:
                out[i] = False
                continue
        t_end = min(t1[i], t0[i] + t_move[i])
        if t1[i] > t_end:  # at rest after arriving: the deadline of the held position
            stay = t_move[i] if math.isfinite(t_move[i]) else 0.0
            qx, qy = xx + wx * stay, xy + wy * stay
            r = math.hypot(qx, qy)
            psi = math.pi if r < 1e-12 else math.atan2(qy, qx)
            if psi < -_HALF_PI:
                psi += _TWO_PI
            d = psi + math.pi - psi_e[i] + tol
            if d < 0:
                out[i] = False
            elif d < _HALF_PI and math.sin(d) * r_e[i] / v_e < t1[i]:
                out[i] = False
    return out
