"""The compiled kernels of `solve_grid` and the batched solves built on them.

* each kernel (`vistrack.policies.corner.kernels`) against the numpy form it replaced, kept here as
  the reference (same arithmetic, array operations instead of a loop per row): the discrete
  answers (roots found, fail / win events, verdicts) are identical, the floats equal up to the
  last bits of libm's sin/cos against numpy's SIMD versions;
* `solve_grid` with one wedge angle per row answers every row exactly as a call of its own, in any
  order and beside any other rows (what lets the batched policies put every world's unsure cells
  into one call and still equal the scalar policies);
* the distance-weighted field that solves only the unsure corners it needs equals the field from
  every corner solved.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.policies.test_fields import free_points
from vistrack.envs.maps import load_map
from vistrack.policies.corner import geometry as geo
from vistrack.policies.corner import kernels, solve_grid
from vistrack.policies.corner.grid import _BISECT_ITERS, _FRAC
from vistrack.policies.corner.grid_ride import _RIDE_MAX_STEPS, _RIDE_STEP
from vistrack.policies.corner.visibility import ANGLE_TOL, phi_batch
from vistrack.policies.fields import _unit, field_headings, solve_local
from vistrack.policies.map_corners import MapCorners


def ride_numpy(alpha1, beta, sat):
    """The vectorised RK4 ride `grid_ride.ride` used before its kernel: (end, records)."""
    h = _RIDE_STEP
    out = np.sin(alpha1)
    live = np.nonzero(beta > 1e-12)[0]
    a, bt, s = alpha1[live].copy(), beta[live], sat[live]
    rec = [(np.arange(len(alpha1)), alpha1.copy(), beta.copy())]

    def f(x, y):
        return np.cos(x) * np.sin(y), np.sin(y - x)

    for _ in range(_RIDE_MAX_STEPS):
        if not len(live):
            break
        k1a, k1b = f(a, bt)
        k2a, k2b = f(a + 0.5 * h * k1a, bt + 0.5 * h * k1b)
        k3a, k3b = f(a + 0.5 * h * k2a, bt + 0.5 * h * k2b)
        k4a, k4b = f(a + h * k3a, bt + h * k3b)
        na = a + h / 6 * (k1a + 2 * k2a + 2 * k3a + k4a)
        nb = bt + h / 6 * (k1b + 2 * k2b + 2 * k3b + k4b)
        failed, apex = nb <= 0.0, nb >= geo.HALF_PI
        saturated = ~failed & (na >= s)
        with np.errstate(invalid="ignore", divide="ignore"):
            a_fail = a + (na - a) * bt / (bt - nb)
        out[live[failed]] = np.sin(a_fail[failed])
        out[live[(apex | saturated) & ~failed]] = np.nan
        rec.append((live, np.where(failed, a_fail, na), np.where(failed, 0.0, nb)))
        keep = ~(failed | apex | saturated)
        live, a, bt, s = live[keep], na[keep], nb[keep], s[keep]
    out[live] = np.sin(np.minimum(a, geo.HALF_PI))
    r, ra, rb = (np.concatenate(x) for x in zip(*rec, strict=True))
    order = np.lexsort((ra, r))
    return out, (r[order], ra[order], rb[order])


def test_ride_kernel_equals_the_numpy_ride():
    rng = np.random.default_rng(0)
    n = 400
    alpha1 = rng.uniform(0.0, 1.4, n)
    beta = np.where(rng.random(n) < 0.05, 0.0, rng.uniform(0.0, 1.5, n))
    sat = rng.uniform(0.2, 2.0, n)
    end, row, a, b = kernels.ride(alpha1, beta, sat, _RIDE_STEP, _RIDE_MAX_STEPS)
    order = np.lexsort((a, row))  # as `grid_ride._beta_at` reads them (alpha may step back at a failure)
    row, a, b = row[order], a[order], b[order]
    ref_end, (r_row, r_a, r_b) = ride_numpy(alpha1, beta, sat)
    assert (np.isnan(end) == np.isnan(ref_end)).all()  # the same wins
    assert 10 < np.isnan(end).sum() < n - 10  # both kinds of end occur
    np.testing.assert_allclose(end, ref_end, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(row, r_row)  # the same number of steps per ride
    np.testing.assert_allclose(a, r_a, rtol=0, atol=1e-12)
    np.testing.assert_allclose(b, r_b, rtol=0, atol=1e-12)


def roots_numpy(lo, hi, ap, lam):
    """`grid._class2`'s stage-1 root search before its kernel."""
    grid = lo[:, None] + (hi - lo)[:, None] * _FRAC[None, :]
    g = geo.junction_residual(grid, ap[:, None], lam[:, None])
    change = (np.signbit(g[:, :-1]) != np.signbit(g[:, 1:])) & (hi > lo)[:, None]
    row, col = np.nonzero(change)
    a, b, ga = grid[row, col], grid[row, col + 1], g[row, col]
    for _ in range(_BISECT_ITERS):
        mid = 0.5 * (a + b)
        gm = geo.junction_residual(mid, ap[row], lam[row])
        same = np.signbit(gm) == np.signbit(ga)
        a, ga = np.where(same, mid, a), np.where(same, gm, ga)
        b = np.where(same, b, mid)
    return row, 0.5 * (a + b)


def test_junction_roots_kernel_equals_the_numpy_search():
    rng = np.random.default_rng(1)
    n = 3000
    ap = rng.uniform(0.0, 1.5, n)
    lam = np.exp(rng.uniform(-1.0, 2.0, n))
    lo, hi = ap + 1e-12, rng.uniform(0.0, geo.HALF_PI, n) - 1e-12
    row, alpha = kernels.junction_roots(lo, hi, ap, lam, _FRAC, _BISECT_ITERS)
    r_row, r_alpha = roots_numpy(lo, hi, ap, lam)
    assert len(row) > 500  # rows with one and with several roots
    assert (np.bincount(row) > 1).any()
    np.testing.assert_array_equal(row, r_row)
    np.testing.assert_allclose(alpha, r_alpha, rtol=0, atol=1e-13)


def loss_numpy(x, wh, t0, h, psi_e, r_e, v_e, knots):
    """`visibility._moving_loss` after the roots, before its kernel."""
    m = len(x)
    sig = np.empty((m, 2 * knots.shape[1] - 1))
    sig[:, 0::2] = knots
    sig[:, 1::2] = 0.5 * (knots[:, :-1] + knots[:, 1:])

    def alive(s, rows):
        p = x[rows, None, :] + wh[rows, None, :] * s[..., None]
        return phi_batch(p, t0[rows, None] + h[rows, None] * s, psi_e[rows, None], r_e[rows, None], v_e) >= 0

    ok = alive(sig, slice(None))
    out = np.full(m, np.inf)
    bad = np.nonzero(~ok.all(axis=1))[0]
    i = np.argmax(~ok[bad], axis=1)
    out[bad[i == 0]] = t0[bad[i == 0]]
    rows = bad[i > 0]
    lo, hi = sig[rows, i[i > 0] - 1], sig[rows, i[i > 0]]
    for _ in range(64):
        mid = 0.5 * (lo + hi)
        good = alive(mid[:, None], rows)[:, 0]
        lo, hi = np.where(good, mid, lo), np.where(good, hi, mid)
    out[rows] = t0[rows] + h[rows] * lo
    return out


def test_first_loss_kernel_equals_the_numpy_bisection():
    rng = np.random.default_rng(2)
    n, v_e = 2000, 0.8
    r = rng.uniform(0.2, 5.0, n)
    ang = rng.uniform(0.0, math.pi, n)
    x = np.c_[r * np.cos(ang), r * np.sin(ang)]
    wh = rng.normal(0.0, 3.0, (n, 2))
    t0, h = rng.uniform(0.0, 1.0, n), rng.uniform(0.1, 3.0, n)
    psi_e, r_e = rng.uniform(0.5, 3.5, n), rng.uniform(1.0, 6.0, n)
    knots = np.sort(np.c_[np.zeros(n), rng.uniform(0, 1, (n, 4)), np.ones(n)], axis=1)
    got = kernels.moving_loss(x, wh, t0, h, psi_e, r_e, v_e, knots, ANGLE_TOL, 64)
    want = loss_numpy(x, wh, t0, h, psi_e, r_e, v_e, knots)
    assert (np.isinf(got) == np.isinf(want)).all() and 100 < np.isinf(got).sum() < n - 100
    assert (got == t0).sum() == (want == t0).sum() > 10
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)


def random_games(n: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    th = rng.choice([0.4, 1.1, math.pi / 2, 2.0, 2.7], n)
    r = np.exp(rng.uniform(-2.0, 2.0, (n, 2)))
    psi = rng.uniform(0, 1, (n, 2)) * (2 * math.pi - th[:, None])
    pts = r[..., None] * np.stack([np.cos(psi), np.sin(psi)], axis=-1)
    return pts[:, 0], pts[:, 1], th


def test_solve_grid_rows_do_not_depend_on_their_neighbours():
    p, e, th = random_games(4000, seed=3)
    whole = solve_grid(p, e, wedge_angle=th, v_e=0.9)
    assert (whole.code == 3).sum() >= 20  # class 2 rows (ride and exit searches) are in the sample
    perm = np.random.default_rng(4).permutation(len(p))
    shuffled = solve_grid(p[perm], e[perm], wedge_angle=th[perm], v_e=0.9)
    for field in ("time", "code", "heading", "switch_time", "target"):
        np.testing.assert_array_equal(getattr(shuffled, field), getattr(whole, field)[perm])
    for w in np.unique(th):  # one wedge per call (a number) gives the same rows
        sel = th == w
        alone = solve_grid(p[sel], e[sel], wedge_angle=float(w), v_e=0.9)
        np.testing.assert_array_equal(alone.time, whole.time[sel])
        np.testing.assert_array_equal(alone.heading, whole.heading[sel])
    for k in np.flatnonzero(whole.code == 3)[:5]:  # and a row alone
        one = solve_grid(p[k], e[k], wedge_angle=float(th[k]), v_e=0.9)
        assert one.time[0] == whole.time[k] and (one.heading[0] == whole.heading[k]).all()


def test_solve_grid_wedge_array_errors_name_the_row():
    p, e, th = random_games(4, seed=5)
    with pytest.raises(ValueError, match=r"wedge_angle\[2\] must be in \(0, pi\)"):
        solve_grid(p, e, wedge_angle=np.array([1.0, 1.0, 3.5, 1.0]), v_e=0.8)
    with pytest.raises(ValueError, match=r"one per cell"):
        solve_grid(p, e, wedge_angle=np.ones(3), v_e=0.8)


def distance_field_all_solved(mc, p, e, v_p, v_e):
    """The distance-weighted field with every corner's game solved (`solve_local`), as before the
    lazy solves: per point the kept corner of least d_p + d_e, then lowest index."""
    loc = solve_local(mc, p, e, v_p=v_p, v_e=v_e)
    total = np.zeros((len(p), 2))
    if len(loc.point):
        v = mc.vertices[loc.corner]
        d = np.hypot(*(p[loc.point] - v).T) + np.hypot(*(e[loc.point] - v).T)
        order = np.lexsort((loc.corner, d, loc.point))
        pts = loc.point[order]
        win = order[np.r_[True, pts[1:] != pts[:-1]]]
        total[loc.point[win]] = loc.heading[win]
    u, f = _unit(e - p), _unit(total)
    fallback = ~np.any(f != 0, axis=1)
    h = _unit(f + 0.5 * u)
    return np.where((fallback | ~np.any(h != 0, axis=1))[:, None], u, h), fallback


@pytest.mark.parametrize("name", ["pillars", "office", "random"])
def test_lazy_distance_field_equals_every_corner_solved(name):
    tmap = load_map(name)
    mc = MapCorners.of(tmap)
    p, e = free_points(tmap, 600, seed=6), free_points(tmap, 600, seed=7)
    n = min(len(p), len(e))
    p, e = p[:n], e[:n]
    h, fb = field_headings(mc, p, e, v_p=1.0, v_e=0.8, weighting="distance")
    want_h, want_fb = distance_field_all_solved(mc, p, e, 1.0, 0.8)
    np.testing.assert_array_equal(h, want_h)
    np.testing.assert_array_equal(fb, want_fb)


def test_interp_rows_is_np_interp_on_each_ride():
    rng = np.random.default_rng(8)
    counts = rng.integers(1, 40, 50)
    row = np.repeat(np.arange(50), counts)
    xp = np.concatenate([np.sort(np.round(rng.uniform(0, 1.5, c), 2)) for c in counts])  # with repeats
    fp = rng.uniform(0, 1.5, len(xp))
    start = np.searchsorted(row, np.arange(51))
    q_rows = rng.integers(0, 50, 3000)
    q = np.where(rng.random(3000) < 0.2, xp[start[q_rows]], rng.uniform(-0.1, 1.6, 3000))
    got = kernels.interp_rows(q_rows, q, start, xp, fp)
    want = [np.interp(v, xp[start[k]:start[k + 1]], fp[start[k]:start[k + 1]]) for k, v in zip(q_rows, q, strict=True)]
    np.testing.assert_array_equal(got, want)
