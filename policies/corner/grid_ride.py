"""Vectorised stage 2 of class 2 for `solve_grid`: the ride on l_t and the best tangent exit.

Scale-free variables (canonical frame of `geometry`): alpha (t = T_e sin alpha) and
beta, the inward tilt of the riding pursuer's velocity from the tangential direction, so that
its radius is r = k cos(alpha) cos(beta) with k = v_p T_e. Riding at full speed while matching
l_t's angular speed gives, in a parameter s,
    d alpha / ds = cos(alpha) sin(beta),    d beta / ds = sin(beta - alpha),
which has no parameters and no singularity where the ride ends (beta = 0: the pursuer can no
longer match; beta = pi/2: it reaches O). See `class2` for why and how the ride is left
on a straight tangent run (the exit) when that tracks longer.
"""

from __future__ import annotations

import numpy as np

from vistrack.policies.corner import geometry as geo
from vistrack.policies.corner import visibility as vis

_RIDE_STEP = 0.005
_RIDE_MAX_STEPS = 6000
_EXIT_LEVELS = 24
_EXIT_ROUNDS = 3


def ride(alpha1: np.ndarray, u1: np.ndarray, alpha_sat: np.ndarray):
    """Integrate the ride. Returns (end, records).

    end: sin(alpha) where the ride fails (time / T_e), nan where the pursuer wins (reaches O or
    l_t reaches S* at alpha_sat). records: (row, alpha, beta) arrays of every step, for exits.
    Fixed-step RK4 (step `_RIDE_STEP` in s, at most `_RIDE_MAX_STEPS`), each row on its own in
    the compiled `kernels.ride`.
    """
    from vistrack.policies.corner import kernels

    with np.errstate(invalid="ignore", divide="ignore"):
        beta = np.arccos(np.clip(u1 / np.cos(alpha1), 0.0, 1.0))
    end, row, a, b = kernels.ride(np.ascontiguousarray(alpha1, dtype=np.float64), beta,
                                  np.ascontiguousarray(alpha_sat, dtype=np.float64), _RIDE_STEP, _RIDE_MAX_STEPS)
    return end, (row, a, b)


def _beta_at(records, rows: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """Interpolate the recorded rides: beta of ride `rows` at `alpha` (np.interp on each ride's own
    records, sorted by alpha; compiled). One ride's answer does not depend on the other rides:
    the former single key row * 4 + alpha over every ride rounded alpha to the precision of the
    row number, so a ride's exit search changed in its last bits with its row in the call."""
    from vistrack.policies.corner import kernels

    r, a, b = records
    order = np.lexsort((a, r))
    r, a, b = r[order], a[order], b[order]
    start = np.searchsorted(r, np.arange(int(r.max(initial=-1)) + 2))
    return kernels.interp_rows(np.ascontiguousarray(rows, dtype=np.int64), np.ascontiguousarray(alpha), start, a, b)


def _tangent_survival(x, t_x, v, psi_e, r_e, t_e, t_last, saturates, v_p, v_e, wedge_angle):
    """Tracking time of a straight full-speed run from x at t_x along v (inf: it reaches S*).

    As `class2.Game.survival_along`, all rows at once: the run stops where it enters S*
    (a win); otherwise it tracks until its exact first loss of sight (`visibility`), or
    until T_e when it is still outside S* then; alive at t_last where `saturates` (the sweep has
    reached S*'s ray before T_e) is a win.
    """
    w = v * v_p
    t_s = t_x + vis.star_entry_batch(x, w, wedge_angle)
    loss = vis.first_loss_batch(x, w, t_x, np.full(len(x), np.inf), np.minimum(t_s, t_last), psi_e, r_e, v_e)
    alive = np.isinf(loss)
    r, psi = geo.polar(x + w * (t_e - t_x)[:, None], wedge_angle)
    wins = alive & ((t_s <= t_last) | saturates | geo.in_star(r, psi, wedge_angle))
    return np.where(alive, np.where(wins, np.inf, t_e), loss)


def best_exit(alpha1, alpha_fail, records, k, t_e, psi_e, r_e, alpha_sat, v_p, v_e, wedge_angle):
    """Best tangent exit from each finite ride: tracking time (>= the ride's own end) per row
    (every argument an (n,) array of the rows, wedge_angle included, but v_p and v_e)."""
    n = len(alpha1)
    best = t_e * np.sin(alpha_fail)
    if n == 0:
        return best
    lo, hi = alpha1.copy(), alpha_fail.copy()
    t_last = np.where(alpha_sat < geo.HALF_PI, t_e * np.sin(np.minimum(alpha_sat, geo.HALF_PI)), t_e)
    rows = np.repeat(np.arange(n), _EXIT_LEVELS)
    frac = np.tile(np.linspace(0.0, 1.0, _EXIT_LEVELS), n)
    for _ in range(_EXIT_ROUNDS):
        alpha = lo[rows] + (hi - lo)[rows] * frac
        beta = _beta_at(records, rows, alpha)
        c = geo.sweep_angle(alpha, psi_e[rows], wedge_angle[rows])
        x = (k[rows] * np.cos(alpha) * np.cos(beta))[:, None] * geo.unit(c)
        v = -np.sin(beta)[:, None] * geo.unit(c) + np.cos(beta)[:, None] * geo.unit(c + geo.HALF_PI)
        t_x = t_e[rows] * np.sin(alpha)
        value = _tangent_survival(x, t_x, v, psi_e[rows], r_e[rows], t_e[rows], t_last[rows],
                                  alpha_sat[rows] < geo.HALF_PI, v_p, v_e,
                                  wedge_angle[rows]).reshape(n, _EXIT_LEVELS)
        j = np.argmax(value, axis=1)
        best = np.maximum(best, value[np.arange(n), j])
        step = (hi - lo) / (_EXIT_LEVELS - 1)
        centre = lo + step * j
        lo, hi = np.maximum(centre - step, alpha1), np.minimum(centre + step, alpha_fail)
    return best
