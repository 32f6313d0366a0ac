"""Dense, independent check of a claimed pursuer trajectory in the corner game (tests only).

Never imports the solver. Visibility comes from the reference's reduction (``corner_reference``:
the pursuer in U sees the evader's whole reachable set iff its polar angle is >= c_U(t), in L iff
<= c_L(t), in S* always; strictly after T_c = R_e / v_e only S* does), evaluated along the path at
many times: a uniform grid in t and one in alpha = asin(v_e t / R_e) (l_t turns ever faster as
t -> T_c, so uniform alpha puts samples where the constraint moves). Between samples, every local
minimum of the sampled slack that could reach zero (given the curvature of the samples around it)
is refined with a bounded scalar minimiser (a root bracket), so a dip below zero shorter than the
sampling step is still found; the first loss is then bisected.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from scipy.optimize import minimize_scalar

from tests.policies.corner_reference import constraint_angle
from tests.policies.corner_reference_geometry import free_polar_angle

TOL = 1e-8  # rad: slack accepted as grazing (the solver's own tolerance is 1e-9)


def slack(p: np.ndarray, t: float, e0: np.ndarray, *, wedge_angle: float, v_e: float) -> float:
    """How far (rad) the pursuer at p is inside the set of positions that see all at time t (< 0: lost)."""
    if float(np.hypot(*p)) < 1e-12:
        return 1.0  # O sees all of free space
    psi = float(free_polar_angle(p, wedge_angle))
    lo, hi = math.pi - wedge_angle, math.pi
    if lo <= psi <= hi:
        return min(psi - lo, hi - psi) + 1.0  # in S*: sees everything
    if psi < lo:
        return psi - constraint_angle(t, e0, wedge_angle=wedge_angle, v_e=v_e, side="U")
    return constraint_angle(t, e0, wedge_angle=wedge_angle, v_e=v_e, side="L") - psi


def first_loss(position: Callable[[float], np.ndarray], t_end: float, e0: np.ndarray, *, wedge_angle: float,
               v_e: float, n: int = 2000, tol: float = TOL) -> float:
    """First time in [0, t_end] at which the path loses the evader's reachable set (``inf``: never)."""
    e0 = np.asarray(e0, dtype=float)
    t_c = float(np.hypot(*e0)) / v_e

    def s(t: float) -> float:
        return slack(np.asarray(position(t), dtype=float), t, e0, wedge_angle=wedge_angle, v_e=v_e)

    ts = np.linspace(0.0, t_end, n)
    top = min(t_end, t_c)
    ts = np.unique(np.concatenate([ts, t_c * np.sin(np.linspace(0.0, math.asin(min(top / t_c, 1.0)), n)),
                                   [top, t_end]]))
    vals = np.array([s(float(t)) for t in ts])
    bad = np.nonzero(vals < -tol)[0]
    first_bad = int(bad[0]) if len(bad) else len(ts)
    # Dips between samples: a local minimum is refined by a bounded minimiser (a root bracket) when
    # the slack could reach -tol between its neighbours: below the sampled value by at most
    # h^2 / 8 |s''|, |s''| estimated (x4) from the second differences around it.
    h = np.diff(ts)
    slope = np.diff(vals) / np.maximum(h, 1e-300)
    curv = np.abs(np.diff(slope)) / np.maximum(0.5 * (h[1:] + h[:-1]), 1e-300)  # at samples 1..n-2
    for i in range(1, min(first_bad + 1, len(ts) - 1)):
        if not (vals[i] <= vals[i - 1] and vals[i] <= vals[i + 1]):
            continue
        spread = max(h[i - 1], h[i]) ** 2 / 8 * 4 * max(curv[max(i - 2, 0):i + 1]) + 1e-14
        if vals[i] - spread < -tol:
            res = minimize_scalar(s, bounds=(float(ts[i - 1]), float(ts[i + 1])), method="bounded",
                                  options={"xatol": 1e-13 * max(1.0, t_end)})
            if res.fun < -tol and res.x < (ts[first_bad] if first_bad < len(ts) else math.inf):
                return _bisect(s, float(ts[i - 1]), float(res.x), tol)
    if first_bad == len(ts):
        return math.inf
    if first_bad == 0:
        return 0.0
    return _bisect(s, float(ts[first_bad - 1]), float(ts[first_bad]), tol)


def _bisect(s: Callable[[float], float], lo: float, hi: float, tol: float) -> float:
    """A time between lo (seen) and hi (lost) where the slack crosses -tol (to 1e-14 relative)."""
    while hi - lo > 1e-14 * max(1.0, hi):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if s(mid) >= -tol else (lo, mid)
    return lo


def in_star(p: np.ndarray, wedge_angle: float, tol: float = TOL) -> bool:
    """Whether p is in S* (within tol rad of its rays) or at O."""
    p = np.asarray(p, dtype=float)
    if float(np.hypot(*p)) < 1e-12:
        return True
    psi = float(free_polar_angle(p, wedge_angle))
    return math.pi - wedge_angle - tol <= psi <= math.pi + tol


def check_claim(sol, e0, wedge_angle: float, v_e: float) -> None:
    """The returned trajectory keeps sight until the claimed time (and ends in S* for a win)."""
    e0 = np.asarray(e0, dtype=float)
    claimed = sol.time
    horizon = claimed if math.isfinite(claimed) else sol.end_time()
    lost = first_loss(sol.position, horizon, e0, wedge_angle=wedge_angle, v_e=v_e)
    where = f"{sol.strategy}: claimed T*={claimed!r}, sight lost at {lost!r}"
    if math.isfinite(claimed):
        assert lost >= claimed * (1 - 1e-9), where
    else:
        assert math.isinf(lost), where
        assert in_star(sol.position(sol.end_time()), wedge_angle), f"{where}; the winning path ends outside S*"
