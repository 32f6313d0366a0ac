"""Compiled per-row kernels of `solve_grid` (numba): the loops whose length is fixed per call.

Canonical frame and variables of `vistrack.policies.corner.geometry`. Each kernel is the numpy
form it replaces, written as a loop over rows with the same arithmetic per row, so that

* a row's answer never depends on the other rows of the call (no cross-row state), which is what
  lets a batched policy put many worlds' games into one call and still give each world the scalar
  policy's answer;
* the numpy forms' fixed cost (a few dozen array operations per iteration of a fixed-length loop,
  whatever the number of rows) is gone: a ride of 300 RK4 steps or a bisection of 64 halvings
  costs the same per row as its arithmetic.

They agree with the numpy forms they replace to the last bits of libm's sin/cos/atan2 (numpy's
SIMD versions of those functions may differ from libm's by one unit in the last place):
`tests/policies/test_corner_kernels.py` checks that against the numpy forms, kept there.
Kernels compile once per machine (``cache=True``).
"""

from __future__ import annotations

import math

import numba
import numpy as np

_HALF_PI = 0.5 * math.pi
_TWO_PI = 2.0 * math.pi


@numba.njit(cache=True, inline="always")
def _rk4(a, bt, h):  # pragma: no cover - compiled
    """One RK4 step of d alpha / ds = cos(alpha) sin(beta), d beta / ds = sin(beta - alpha)."""
    k1a, k1b = math.cos(a) * math.sin(bt), math.sin(bt - a)
    a2, b2 = a + 0.5 * h * k1a, bt + 0.5 * h * k1b
    k2a, k2b = math.cos(a2) * math.sin(b2), math.sin(b2 - a2)
    a3, b3 = a + 0.5 * h * k2a, bt + 0.5 * h * k2b
    k3a, k3b = math.cos(a3) * math.sin(b3), math.sin(b3 - a3)
    a4, b4 = a + h * k3a, bt + h * k3b
    k4a, k4b = math.cos(a4) * math.sin(b4), math.sin(b4 - a4)
    na = a + h / 6 * (k1a + 2 * k2a + 2 * k3a + k4a)
    nb = bt + h / 6 * (k1b + 2 * k2b + 2 * k3b + k4b)
    return na, nb


@numba.njit(cache=True)
def _grow(buf, need):  # pragma: no cover - compiled
    """buf, or a copy of it with room for at least `need` entries (doubling)."""
    if need <= len(buf):
        return buf
    out = np.empty(max(need, 2 * len(buf)), dtype=buf.dtype)
    out[:len(buf)] = buf
    return out


@numba.njit(cache=True)
def ride(alpha1, beta, alpha_sat, h, max_steps):  # pragma: no cover - compiled
    """Every row's ride (see `grid_ride.ride`): (end, rec_row, rec_alpha, rec_beta), the records of
    each row in order (its start, then every step), rows in order."""
    m = len(alpha1)
    end = np.empty(m)
    rec_row = np.empty(64 * m + 16, dtype=np.int64)
    rec_a = np.empty(len(rec_row))
    rec_b = np.empty(len(rec_row))
    at = 0
    for i in range(m):
        a, bt, sat = alpha1[i], beta[i], alpha_sat[i]
        rec_row, rec_a, rec_b = _grow(rec_row, at + 1), _grow(rec_a, at + 1), _grow(rec_b, at + 1)
        rec_row[at], rec_a[at], rec_b[at] = i, a, bt
        at += 1
        end[i] = math.sin(a)  # immediate failure when beta == 0
        if bt <= 1e-12:
            continue
        for _ in range(max_steps):
            na, nb = _rk4(a, bt, h)
            rec_row, rec_a, rec_b = _grow(rec_row, at + 1), _grow(rec_a, at + 1), _grow(rec_b, at + 1)
            rec_row[at] = i
            if nb <= 0.0:  # fails: the pursuer can no longer match l_t
                a_fail = a + (na - a) * bt / (bt - nb)
                rec_a[at], rec_b[at] = a_fail, 0.0
                at += 1
                end[i] = math.sin(a_fail)
                break
            rec_a[at], rec_b[at] = na, nb
            at += 1
            if nb >= _HALF_PI or na >= sat:  # reaches O, or l_t reaches S*: a win
                end[i] = math.nan
                break
            a, bt = na, nb
        else:
            end[i] = math.sin(min(a, _HALF_PI))  # still matching when the disc reaches O
    return end, rec_row[:at], rec_a[:at], rec_b[:at]


@numba.njit(cache=True, inline="always")
def _phi(px, py, t, psi_e, r_e, v_e, tol):  # pragma: no cover - compiled
    """`visibility.phi_batch` of one point."""
    r = math.hypot(px, py)
    psi = math.atan2(py, px)
    if psi < -_HALF_PI:
        psi += _TWO_PI
    if r < 1e-12:
        psi = math.pi
    d = psi + math.pi - psi_e + tol
    kt = 1.0 if t >= r_e / v_e else min(v_e * t / r_e, 1.0)
    return r * (math.sin(min(d, _HALF_PI)) - kt)


@numba.njit(cache=True)
def moving_loss(x, wh, t0, h, psi_e, r_e, v_e, knots, tol, iters):  # pragma: no cover - compiled
    """`visibility._moving_loss` after the quartic's roots: per row, the verdict at the sorted
    knots (m, K) and midway between them; the first loss of sight bisected `iters` times
    (``inf``: none)."""
    m, nk = knots.shape
    out = np.full(m, np.inf)
    for i in range(m):
        prev = -1.0
        for j in range(2 * nk - 1):
            s = knots[i, j // 2] if j % 2 == 0 else 0.5 * (knots[i, j // 2] + knots[i, j // 2 + 1])
            if _phi(x[i, 0] + wh[i, 0] * s, x[i, 1] + wh[i, 1] * s, t0[i] + h[i] * s, psi_e[i], r_e[i], v_e,
                    tol) >= 0:
                prev = s
                continue
            if j == 0:
                out[i] = t0[i]
                break
            lo, hi = prev, s
            for _ in range(iters):
                mid = 0.5 * (lo + hi)
                if _phi(x[i, 0] + wh[i, 0] * mid, x[i, 1] + wh[i, 1] * mid, t0[i] + h[i] * mid, psi_e[i], r_e[i],
                        v_e, tol) >= 0:
                    lo = mid
                else:
                    hi = mid
            out[i] = t0[i] + h[i] * lo
            break
    return out


@numba.njit(cache=True, inline="always")
def _residual(alpha, ap, lam):  # pragma: no cover - compiled
    """`geometry.junction_residual` of one angle."""
    s = math.sin(alpha)
    u, v = lam * s, math.sin(alpha - ap)
    w = math.sin(ap) / s
    return u * u - v * v - w * w


@numba.njit(cache=True, inline="always")
def _neg(g):  # pragma: no cover - compiled
    """np.signbit."""
    return math.copysign(1.0, g) < 0


@numba.njit(cache=True)
def junction_roots(lo, hi, ap, lam, frac, iters):  # pragma: no cover - compiled
    """`grid._class2`'s stage-1 roots: per row, the sign changes of the junction residual on the
    grid lo + (hi - lo) frac, each bisected `iters` times. Returns (row, alpha1), rows in order and
    each row's roots in increasing alpha."""
    m, n = len(lo), len(frac)
    count = np.zeros(m, dtype=np.int64)
    for i in range(m):
        if hi[i] > lo[i]:
            g0 = _residual(lo[i] + (hi[i] - lo[i]) * frac[0], ap[i], lam[i])
            for j in range(1, n):
                g1 = _residual(lo[i] + (hi[i] - lo[i]) * frac[j], ap[i], lam[i])
                if _neg(g0) != _neg(g1):
                    count[i] += 1
                g0 = g1
    row = np.empty(int(count.sum()), dtype=np.int64)
    alpha = np.empty(len(row))
    k = 0
    for i in range(m):
        if count[i] == 0:
            continue
        a_prev = lo[i] + (hi[i] - lo[i]) * frac[0]
        g0 = _residual(a_prev, ap[i], lam[i])
        for j in range(1, n):
            a_next = lo[i] + (hi[i] - lo[i]) * frac[j]
            g1 = _residual(a_next, ap[i], lam[i])
            if _neg(g0) != _neg(g1):
                a, b, ga = a_prev, a_next, g0
                for _ in range(iters):
                    mid = 0.5 * (a + b)
                    gm = _residual(mid, ap[i], lam[i])
                    if _neg(gm) == _neg(ga):
                        a, ga = mid, gm
                    else:
                        b = mid
                row[k], alpha[k] = i, 0.5 * (a + b)
                k += 1
            a_prev, g0 = a_next, g1
    return row, alpha


@numba.njit(cache=True, inline="always")
def _cell(values, base, fe, fp, fr, n_e, n_p, n_r):  # pragma: no cover - compiled
    """The 8 nodes of one row's grid cell (fractional node indices fe, fp, fr; node k of its table at
    row base + k of the flat (nodes, 5) `values`: tau, heading x, y, wins, code).

    Returns (tau, hx, hy, wins, sure, idx): idx is the cell's first node (the others are idx plus
    `cell_offsets`); a sure row (every node with a non-zero trilinear weight a
    pursuer win, or every one not, all of one strategy) gets the trilinear tau and heading and the
    common verdict; the others the nearest node's (the first of largest weight)."""
    i0 = min(int(fe), n_e - 2)
    j0 = min(int(fp), n_p - 2)
    l0 = min(int(fr), n_r - 2)
    t0, t1, t2 = fe - i0, fp - j0, fr - l0
    idx = base + (i0 * n_p + j0) * n_r + l0
    all_win, no_win = True, True
    code_lo, code_hi = np.inf, -np.inf
    s0, s1, s2 = 0.0, 0.0, 0.0
    best, best_w = 0, -1.0
    for c in range(8):
        di, dj, dk = c >> 2, (c >> 1) & 1, c & 1
        w = ((t0 if di else 1.0 - t0) * (t1 if dj else 1.0 - t1)) * (t2 if dk else 1.0 - t2)
        node = idx + (di * n_p + dj) * n_r + dk
        if w > best_w:
            best, best_w = node, w
        if w > 0:
            win = values[node, 3] > 0.5
            all_win &= win
            no_win &= not win
            code_lo = min(code_lo, values[node, 4])
            code_hi = max(code_hi, values[node, 4])
        s0 += w * values[node, 0]
        s1 += w * values[node, 1]
        s2 += w * values[node, 2]
    if (all_win or no_win) and code_lo == code_hi:
        return s0, s1, s2, all_win, True, idx
    return values[best, 0], values[best, 1], values[best, 2], values[best, 3] > 0.5, False, idx


@numba.njit(cache=True)
def interp_rows(rows, x, start, xp, fp):  # pragma: no cover - compiled
    """np.interp(x[i], xp[s:t], fp[s:t]) for each i, with s, t = start[rows[i]], start[rows[i] + 1]:
    numpy's own arithmetic (binary search for xp[j] <= x < xp[j + 1], slope form, its nan rules)."""
    out = np.empty(len(x))
    for i in range(len(x)):
        s, t = start[rows[i]], start[rows[i] + 1]
        v = x[i]
        if v >= xp[t - 1]:
            out[i] = fp[t - 1]
            continue
        if v < xp[s]:
            out[i] = fp[s]
            continue
        lo, hi = s, t - 1  # xp[lo] <= v < xp[hi]
        while hi - lo > 1:
            mid = (lo + hi) // 2
            if xp[mid] <= v:
                lo = mid
            else:
                hi = mid
        j = lo
        slope = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j])
        res = slope * (v - xp[j]) + fp[j]
        if math.isnan(res):
            res = slope * (v - xp[j + 1]) + fp[j + 1]
            if math.isnan(res) and fp[j] == fp[j + 1]:
                res = fp[j]
        out[i] = res
    return out


@numba.njit(cache=True, inline="always")
def _mod2pi(x):  # pragma: no cover - compiled
    """np.mod(x, 2 pi) of an atan2 angle (fmod, then the divisor's sign; -0 -> +0)."""
    if x < 0.0:
        return x + _TWO_PI
    return 0.0 if x == 0.0 else x


@numba.njit(cache=True, inline="always")
def _clip(x, lo, hi):  # pragma: no cover - compiled
    """np.clip of one float (nan stays nan)."""
    if x != x:
        return x
    return min(max(x, lo), hi)


@numba.njit(cache=True, error_model="numpy")
def table_query(values, solved, base, th, p, e, v_e, n_e, n_p, n_r, l_min, l_max, tol):  # pragma: no cover - compiled
    """`table._query` row by row: (time (K,), heading (K, 2), unsure (K,), cell (K,)) of pursuers p
    against evaders e, row k in the frame of wedge th[k] with its table's nodes from base[k] (see
    there); cell[k] is the first of the 8 nodes row k read (`cell_offsets`) where one of them is not
    `solved` yet (its answer is then wrong: solve them and ask again), else -1 (also where it read
    none: star, hidden, decided exactly)."""
    k_rows = len(th)
    time = np.empty(k_rows)
    heading = np.empty((k_rows, 2))
    unsure = np.empty(k_rows, dtype=np.bool_)
    cell = np.empty(k_rows, dtype=np.int64)
    for k in range(k_rows):
        c, s = math.cos(th[k]), math.sin(th[k])
        low = _mod2pi(math.atan2(p[k, 1], p[k, 0])) > math.pi  # mirror L onto U across pi - theta/2
        cm, sm, sign = (c, s, -1.0) if low else (1.0, 0.0, 1.0)
        pcx, pcy = cm * p[k, 0] - sm * p[k, 1], -sm * p[k, 0] + sign * cm * p[k, 1]
        ecx, ecy = cm * e[k, 0] - sm * e[k, 1], -sm * e[k, 0] + sign * cm * e[k, 1]
        r_p, r_e = math.hypot(pcx, pcy), math.hypot(ecx, ecy)
        psi_p, psi_e = _mod2pi(math.atan2(pcy, pcx)), _mod2pi(math.atan2(ecy, ecx))
        if _TWO_PI - psi_e < 1e-12:
            psi_e = 0.0
        top = _TWO_PI - th[k]
        star = r_p == 0.0 or (psi_p >= math.pi - th[k] - tol and psi_p <= math.pi + tol)
        hidden = not star and (psi_e > psi_p + math.pi + tol or r_e == 0.0 or psi_e > top + 1e-12
                               or psi_p > top + 1e-12)
        fe = _clip((psi_p + math.pi - psi_e) / (psi_p + math.pi), 0.0, 1.0) * (n_e - 1)
        fp = _clip(psi_p / (math.pi - th[k]), 0.0, 1.0) * (n_p - 1)
        fr = (_clip(np.log(r_p / r_e), l_min, l_max) - l_min) * ((n_r - 1) / (l_max - l_min))
        if not math.isfinite(fr):
            fr = 0.0
        tau, hx, hy, wins, sure, idx = _cell(values, base[k], fe, fp, fr, n_e, n_p, n_r)
        unsure[k] = not star and not hidden and not sure
        cell[k] = -1
        if not star and not hidden:
            for c in range(8):
                if not solved[idx + ((c >> 2) * n_p + ((c >> 1) & 1)) * n_r + (c & 1)]:
                    cell[k] = idx
                    break
        n = math.hypot(hx, hy)
        ok = n > 1e-12
        hx, hy = hx / (n if ok else 1.0), hy / (n if ok else 1.0)
        t = math.inf if wins else tau * r_e / v_e
        if star:
            t = math.inf
            den = r_p if r_p > 0 else math.inf
            hx, hy = -pcx / den, -pcy / den
        elif hidden:
            t, hx, hy = 0.0, 0.0, 0.0
        elif not ok:
            hx, hy = 0.0, 0.0
        time[k] = t
        heading[k, 0], heading[k, 1] = cm * hx - sm * hy, -sm * hx + sign * cm * hy
    return time, heading, unsure, cell


def cell_offsets(n_p, n_r):
    """The 8 nodes of a grid cell as offsets from its first node (`_cell`'s order)."""
    return np.array([(c >> 2) * n_p * n_r + ((c >> 1) & 1) * n_r + (c & 1) for c in range(8)], dtype=np.int64)
