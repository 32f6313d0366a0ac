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
gain is up to ~9% of T*, and it can turn a finite ride into a pursuer win (scripts/class2_gain.py).
With t_x = end of the ride the paper's answer is one of the candidates, so the result is never
worse than the paper's; `CLASS2_MODES` "paper" skips the exit (and takes the largest T1).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from vistrack.policies.corner import geometry as geo
from vistrack.policies.corner import visibility as vis
from vistrack.policies.corner.geometry import ANGLE_TOL

CLASS2_MODES = ("exit", "paper")
"""Class-2 rules: "exit" (leave l_t at the best moment, the default) or "paper" (ride to the end)."""
_EXIT_SAMPLES = 64
_GOLDEN_ITERS = 30


class Game:
    """One canonical configuration: the evader's disc sweep and the pursuer's speed."""

    def __init__(self, psi_e: float, r_e: float, v_p: float, v_e: float, wedge_angle: float) -> None:
        self.psi_e, self.r_e, self.v_p, self.v_e, self.wedge = psi_e, r_e, v_p, v_e, wedge_angle
        self.t_e = float(geo.corner_time(r_e, v_e))
        self.saturates = 2 * math.pi - wedge_angle - psi_e < geo.HALF_PI  # the disc meets the far edge first
        alpha_end = min(2 * math.pi - wedge_angle - psi_e, geo.HALF_PI)
        self.t_c = self.t_e * math.sin(alpha_end)  # when the sweep reaches S*'s ray (or the disc O)

    def sweep(self, t: float) -> float:
        """c(t) (scalar `geometry.sweep_at`)."""
        if t > self.t_e:
            return math.pi - self.wedge
        alpha = math.asin(min(max(self.v_e * t / self.r_e, 0.0), 1.0))
        return min(self.psi_e + alpha, 2 * math.pi - self.wedge) - math.pi

    def sweep_many(self, t: np.ndarray) -> np.ndarray:
        """`sweep` of an array of times (numpy's functions: the same angles to the last bits)."""
        alpha = np.arcsin(np.clip(self.v_e * t / self.r_e, 0.0, 1.0))
        c = np.minimum(self.psi_e + alpha, 2 * math.pi - self.wedge) - math.pi
        return np.where(t > self.t_e, math.pi - self.wedge, c)

    def run_loss(self, x: np.ndarray, target: np.ndarray, t0: float, t1: float) -> float:
        """Tracking time of the full-speed run x -> target leaving at t0 (then holding there),
        checked exactly on [t0, min(t1, t_c)]: ``inf`` if it keeps the disc visible throughout."""
        d = np.asarray(target, dtype=np.float64) - x
        length = float(np.hypot(*d))
        w = d * (self.v_p / length) if length > 0 else np.zeros(2)
        return vis.first_loss(x, w, t0, length / self.v_p, min(t1, self.t_c), self.psi_e, self.r_e, self.v_e)

    def keeps_sight(self, x: np.ndarray, target: np.ndarray, t0: float, t1: float) -> bool:
        """Whether the run x -> target leaving at t0 sees the disc at every time of [t0, t1]."""
        return t1 <= t0 or math.isinf(self.run_loss(x, target, t0, t1))

    def survival_along(self, x: np.ndarray, t_x: float, direction: np.ndarray) -> tuple[float, float]:
        """(tracking time, stop time) of a full-speed straight run from x at t_x along `direction`.

        The run stops where it enters S* (a win: tracking time ``inf``); otherwise it runs on
        until it loses the disc (both times the loss), or until the disc reaches O at T_e while
        the run is still outside S* (both T_e). Decided exactly (`visibility`).
        """
        w = np.asarray(direction, dtype=np.float64) * self.v_p
        t_s = t_x + vis.star_entry(x, w, self.wedge)
        loss = vis.first_loss(x, w, t_x, math.inf, min(t_s, self.t_c), self.psi_e, self.r_e, self.v_e)
        if math.isfinite(loss):
            return loss, loss
        if t_s <= self.t_c:
            return math.inf, t_s
        if self.saturates:  # alive when the sweep reaches S*'s ray: in S* (up to ANGLE_TOL)
            return math.inf, self.t_c
        end = x + w * (self.t_e - t_x)
        if geo.in_star(*geo.polar(end, self.wedge), self.wedge):
            return math.inf, self.t_e
        return self.t_e, self.t_e


def junction_roots(alpha_p: float, lam: float, alpha_end: float) -> list[float]:
    """All roots of the stage-1 equation in [alpha_p, alpha_end), largest first.

    alpha_p = 0 (pursuer, O and evader collinear: the pursuer starts on l_t) is itself a root,
    with the junction at the pursuer's start (T1 = 0), when the pursuer can match l_t's initial
    angular speed (lam >= 1, i.e. v_p / R_p >= v_e / R_e).
    """
    lo, hi = alpha_p + 1e-12, alpha_end - 1e-12
    start = [alpha_p] if alpha_p <= ANGLE_TOL and lam >= 1.0 else []
    if hi <= lo:
        return start
    grid = np.linspace(lo, hi, 2001)
    g = geo.junction_residual(grid, alpha_p, lam)
    roots = [brentq(lambda a: float(geo.junction_residual(a, alpha_p, lam)), grid[i], grid[i + 1], xtol=1e-14)
             for i in np.nonzero(np.signbit(g[:-1]) != np.signbit(g[1:]))[0]]
    return sorted(roots + start, reverse=True)


class RideCurve:
    """The ride of stage 2: ``curve(t)`` is the position, ``curve.velocity(t)`` the unit direction,
    ``curve.many(ts)`` the positions (n, 2) at an array of times in one pass (the ride's dense
    output evaluated on the array: the same curve to the last bits, not bit for bit `curve(t)`)."""

    def __init__(self, position: Callable[[float], np.ndarray], velocity: Callable[[float], np.ndarray],
                 many: Callable[[np.ndarray], np.ndarray] | None = None) -> None:
        self._position, self.velocity = position, velocity
        self.many = many if many is not None else (lambda ts: np.array([position(float(t)) for t in ts]))

    def __call__(self, t: float) -> np.ndarray:
        return self._position(t)


def ride(game: Game, t1: float, rho: float) -> tuple[float, bool, RideCurve]:
    """Stage 2 from radius rho on l_t at time t1: (end time, pursuer wins?, the ride's curve)."""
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
    saturates = game.saturates
    t_stop = game.t_c if saturates else game.t_e * (1 - 1e-13)
    immediate = fail(t1, np.array([rho])) <= 1e-12 * v_p or t_stop <= t1  # cannot match l_t even at t1
    if immediate:
        def radius(t: float) -> float:
            return rho
    else:
        sol = solve_ivp(rhs, (t1, t_stop), [rho], events=(fail, apex), rtol=1e-11, atol=1e-13, dense_output=True)
        last = [math.nan, 0.0]  # the latest (t, radius): the exit search asks position and velocity at one t

        def radius(t: float) -> float:
            if not t == last[0]:
                last[0], last[1] = t, max(float(sol.sol(t)[0]), 0.0)
            return last[1]

    def position(t: float) -> np.ndarray:
        r, ang = radius(t), game.sweep(t)
        return np.array([r * math.cos(ang), r * math.sin(ang)])

    def velocity(t: float) -> np.ndarray:
        """Unit direction of the ride: tangential as fast as l_t turns, the rest inward."""
        r, ang = radius(t), game.sweep(t)
        tangential = min(r * adot(t) / v_p, 1.0)
        radial = -math.sqrt(max(1.0 - tangential**2, 0.0))
        c, s = math.cos(ang), math.sin(ang)
        return np.array([radial * c - tangential * s, radial * s + tangential * c])

    def many(ts: np.ndarray) -> np.ndarray:
        ts = np.asarray(ts, dtype=np.float64)
        r = np.full(len(ts), rho) if immediate else np.maximum(sol.sol(ts)[0], 0.0)
        ang = game.sweep_many(ts)
        return np.stack([r * np.cos(ang), r * np.sin(ang)], axis=1)

    curve = RideCurve(position, velocity, many)
    if immediate:
        return t1, False, curve
    if len(sol.t_events[0]):
        return float(sol.t_events[0][0]), False, curve
    if len(sol.t_events[1]):
        return float(sol.t_events[1][0]), True, curve
    return float(sol.t[-1]), saturates, curve  # matched l_t until it reached S* (win) or O was reached


class Class2Path:
    """Stage 1 to `junction`, ride from t1, exit at t_x to `exit_target`; position(t) for t >= t1."""

    def __init__(self, t1: float, t_x: float, ride_pos: Callable[[float], np.ndarray],
                 exit_target: np.ndarray | None, v_p: float) -> None:
        self.t1, self.t_x, self._ride, self.v_p = t1, t_x, ride_pos, v_p
        self._x = ride_pos(t_x)
        self.exits = exit_target is not None
        self._target = self._x if exit_target is None else np.asarray(exit_target)
        self.t_end = t_x + float(np.hypot(*(self._target - self._x))) / v_p

    def ride_positions(self, ts: np.ndarray) -> np.ndarray:
        """Positions (n, 2) on the ride at times ts (each in [t1, t_x]), in one pass (`RideCurve.many`)."""
        many = getattr(self._ride, "many", None)
        return many(ts) if many is not None else np.array([self._ride(float(t)) for t in ts])

    def __call__(self, t: float) -> np.ndarray:
        if t <= self.t_x:
            return self._ride(t)
        d = self._target - self._x
        length = float(np.hypot(*d))
        frac = 1.0 if length == 0 else min(self.v_p * (t - self.t_x) / length, 1.0)
        return self._x + frac * d


def best_exit(game: Game, t1: float, t_end: float,
              position: RideCurve) -> tuple[float, float, np.ndarray | None]:
    """Best exit from the ride on [t1, t_end]: (tracking time, exit time, exit target or None)."""

    velocity = position.velocity

    def value(t_x: float) -> tuple[float, np.ndarray | None]:
        """Tracking time of the straight tangent run leaving the ride at t_x, and where it stops."""
        x, v = position(t_x), velocity(t_x)
        t_tan, t_stop = game.survival_along(x, t_x, v)
        return t_tan, x + v * game.v_p * max(t_stop - t_x, 0.0)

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
