"""Class 2 of the corner game for the scalar solver: switching time, the ride on l_t, the exit.

Canonical frame of `geometry` (pursuer in U). The optimal class-2 path found here is
    stage 1: a straight full-speed run that meets the terminal line l_t with equal angular
             speed at the switching time T1 (a root of `junction_residual`; all roots tried);
    stage 2: ride l_t at full speed, turning inward as fast as matching its angular speed allows;
    exit:    at the best time t_x of the ride, leave l_t on the straight run tangent to the ride
             (velocity continuous, as optimal control with a first-order state constraint has it),
             and keep running straight until the disc is lost or S* is reached.
The exit is where this module departs from the paper, which rides l_t until the angular speeds
part. Leaving l_t is allowed (the paper's Proposition 1 only shows the pursuer cannot *arrive*
on l_t faster than it turns), and a later straight run can outlast the ride: the ride spends
speed on moving inward, while the straight run banks angular slack for the end of the game,
where l_t's angular speed blows up as the evader's disc reaches the corner. Numerically the
gain is up to a few percent of T*, and it can turn a finite ride into a pursuer win. With
t_x = end of the ride the paper's answer is one of the candidates, so the result is never
worse than the paper's.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq, minimize_scalar

from vistrack.policies.corner import geometry as geo

SLACK_TOL = 1e-9  # rad: visibility slack accepted as zero (roundoff at the touching points)
_EXIT_SAMPLES = 64
_GOLDEN_ITERS = 30


class Game:
    """One canonical configuration: the evader's disc sweep and the pursuer's speed."""

    def __init__(self, psi_e: float, r_e: float, v_p: float, v_e: float, wedge_angle: float) -> None:
        self.psi_e, self.r_e, self.v_p, self.v_e, self.wedge = psi_e, r_e, v_p, v_e, wedge_angle
        self.t_e = r_e / v_e
        alpha_end = min(2 * math.pi - wedge_angle - psi_e, geo.HALF_PI)
        self.t_c = self.t_e * math.sin(alpha_end)  # when the sweep reaches S*'s ray (or the disc O)

    def sweep(self, t: float) -> float:
        return float(geo.sweep_at(np.float64(t), np.float64(self.psi_e), np.float64(self.r_e),
                                  np.float64(self.v_e), self.wedge))

    def min_slack(self, x: np.ndarray, target: np.ndarray, t0: float, t1: float) -> float:
        """Smallest psi(t) - c(t) along the straight run x -> target leaving at t0, on [t0, t1]."""
        if t1 <= t0:
            return math.inf
        a = (np.float64(self.v_p), np.float64(self.psi_e), np.float64(self.r_e), np.float64(self.v_e))

        def slack(t: np.ndarray) -> np.ndarray:
            return geo.segment_slack(x, target, a[0], np.atleast_1d(t), a[1], a[2], a[3], self.wedge, t0)

        ts = np.linspace(t0, t1, 513)
        values = slack(ts)
        i = int(np.argmin(values))
        lo, hi = ts[max(i - 1, 0)], ts[min(i + 1, len(ts) - 1)]
        res = minimize_scalar(lambda t: float(slack(np.array([t]))[0]), bounds=(lo, hi), method="bounded",
                              options={"xatol": 1e-12 * max(t1, 1.0)})
        return min(float(values[i]), float(res.fun))

    def survival_along(self, x: np.ndarray, t_x: float, direction: np.ndarray) -> float:
        """Tracking time of a straight full-speed run from x at t_x along `direction` (never stopping)."""
        far = x + direction * self.v_p * (self.t_e - t_x + 1.0)
        a = (np.float64(self.v_p), np.float64(self.psi_e), np.float64(self.r_e), np.float64(self.v_e))

        def slack(t: float) -> float:
            return float(geo.segment_slack(x, far, a[0], np.array([t]), a[1], a[2], a[3], self.wedge, t_x)[0])

        t_last = min(self.t_e, self.t_c)
        ts = np.linspace(t_x, t_last, 513)
        values = geo.segment_slack(x, far, a[0], ts, a[1], a[2], a[3], self.wedge, t_x)
        bad = np.nonzero(values < -SLACK_TOL)[0]
        if not len(bad):
            return math.inf
        i = int(bad[0])
        if i == 0:
            return t_x
        if ts[i] >= self.t_e:  # alive until the disc reaches O, not in S* then
            return self.t_e
        return brentq(lambda t: slack(t) + SLACK_TOL, ts[i - 1], ts[i], xtol=1e-14)


def junction_roots(alpha_p: float, lam: float, alpha_end: float) -> list[float]:
    """All roots of the stage-1 equation in [alpha_p, alpha_end), largest first.

    alpha_p = 0 (pursuer, O and evader collinear: the pursuer starts on l_t) is itself a root,
    with the junction at the pursuer's start (T1 = 0), when the pursuer can match l_t's initial
    angular speed (lam >= 1, i.e. v_p / R_p >= v_e / R_e).
    """
    lo, hi = alpha_p + 1e-12, alpha_end - 1e-12
    start = [alpha_p] if alpha_p <= SLACK_TOL and lam >= 1.0 else []
    if hi <= lo:
        return start
    grid = np.linspace(lo, hi, 2001)
    g = geo.junction_residual(grid, alpha_p, lam)
    roots = [brentq(lambda a: float(geo.junction_residual(a, alpha_p, lam)), grid[i], grid[i + 1], xtol=1e-14)
             for i in np.nonzero(np.signbit(g[:-1]) != np.signbit(g[1:]))[0]]
    return sorted(roots + start, reverse=True)


def ride(game: Game, t1: float, rho: float) -> tuple[float, bool, Callable[[float], np.ndarray]]:
    """Stage 2 from radius rho on l_t at time t1: (end time, pursuer wins?, position(t)).

    The returned position function has an attribute `velocity(t)` (unit direction of motion).
    """
    v_p, v_e, r_e = game.v_p, game.v_e, game.r_e

    def adot(t: float) -> float:
        return v_e / math.sqrt(max(r_e**2 - (v_e * t) ** 2, 1e-300))

    def rhs(t: float, y: np.ndarray) -> list[float]:
        return [-math.sqrt(max(v_p**2 - (y[0] * adot(t)) ** 2, 0.0))]

    def fail(t: float, y: np.ndarray) -> float:
        return v_p - y[0] * adot(t)

    def apex(t: float, y: np.ndarray) -> float:
        return y[0]

    fail.terminal, fail.direction = True, -1  # type: ignore[attr-defined]
    apex.terminal, apex.direction = True, -1  # type: ignore[attr-defined]
    saturates = game.t_c < game.t_e
    t_stop = game.t_c if saturates else game.t_e * (1 - 1e-13)
    if fail(t1, np.array([rho])) <= 1e-12 * v_p or t_stop <= t1:
        return t1, False, lambda t: rho * geo.unit(np.float64(game.sweep(t1)))
    sol = solve_ivp(rhs, (t1, t_stop), [rho], events=(fail, apex), rtol=1e-11, atol=1e-13, dense_output=True)

    def position(t: float) -> np.ndarray:
        return max(float(sol.sol(t)[0]), 0.0) * geo.unit(np.float64(game.sweep(t)))

    def velocity(t: float) -> np.ndarray:
        r = max(float(sol.sol(t)[0]), 0.0)
        ang = game.sweep(t)
        tangential = min(r * adot(t) / v_p, 1.0)
        radial = -math.sqrt(max(1.0 - tangential**2, 0.0))
        return radial * geo.unit(np.float64(ang)) + tangential * geo.unit(np.float64(ang + geo.HALF_PI))

    position.velocity = velocity  # type: ignore[attr-defined]

    if len(sol.t_events[0]):
        return float(sol.t_events[0][0]), False, position
    if len(sol.t_events[1]):
        return float(sol.t_events[1][0]), True, position
    return float(sol.t[-1]), saturates, position  # matched l_t until it reached S* (win) or O was reached


class Class2Path:
    """Stage 1 to `junction`, ride from t1, exit at t_x to `exit_target`; position(t) for t >= t1."""

    def __init__(self, t1: float, t_x: float, ride_pos: Callable[[float], np.ndarray],
                 exit_target: np.ndarray | None, v_p: float) -> None:
        self.t1, self.t_x, self._ride, self.v_p = t1, t_x, ride_pos, v_p
        self._x = ride_pos(t_x)
        self.exits = exit_target is not None
        self._target = self._x if exit_target is None else np.asarray(exit_target)
        self.t_end = t_x + float(np.hypot(*(self._target - self._x))) / v_p

    def __call__(self, t: float) -> np.ndarray:
        if t <= self.t_x:
            return self._ride(t)
        d = self._target - self._x
        length = float(np.hypot(*d))
        frac = 1.0 if length == 0 else min(self.v_p * (t - self.t_x) / length, 1.0)
        return self._x + frac * d


def best_exit(game: Game, t1: float, t_end: float,
              position: Callable[[float], np.ndarray]) -> tuple[float, float, np.ndarray | None]:
    """Best exit from the ride on [t1, t_end]: (tracking time, exit time, exit target or None)."""

    velocity = position.velocity

    def value(t_x: float) -> tuple[float, np.ndarray | None]:
        """Tracking time of the straight tangent run leaving the ride at t_x, and where it stops."""
        x, v = position(t_x), velocity(t_x)
        t_tan = game.survival_along(x, t_x, v)
        horizon = t_tan if math.isfinite(t_tan) else game.t_c
        return t_tan, x + v * game.v_p * max(horizon - t_x, 0.0)

    best = (t_end, t_end, None)
    ts = np.linspace(t1, t_end, _EXIT_SAMPLES)
    vals = [value(t)[0] for t in ts]
    i = int(np.argmax(vals))
    if vals[i] <= t_end:
        return best
    if math.isinf(vals[i]):
        return math.inf, float(ts[i]), value(float(ts[i]))[1]
    lo, hi = ts[max(i - 1, 0)], ts[min(i + 1, len(ts) - 1)]
    g = (math.sqrt(5.0) - 1.0) / 2.0
    x_best, v_best = float(ts[i]), vals[i]
    for _ in range(_GOLDEN_ITERS):
        a, b = hi - g * (hi - lo), lo + g * (hi - lo)
        va, vb = value(a)[0], value(b)[0]
        for t, v in ((a, va), (b, vb)):
            if v > v_best:
                x_best, v_best = t, v
        if va > vb:
            hi = b
        else:
            lo = a
    return v_best, x_best, value(x_best)[1]
