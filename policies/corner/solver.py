"""The optimal pursuer around one convex corner (paper §III), as a library.

Frame and conventions
---------------------
* The obstacle W is the convex wedge with vertex at the origin O whose edges lie along polar
  angle 0 (the +x axis) and polar angle -theta_o (`wedge_angle`, in (0, pi)). Free space is
  psi in [0, 2 pi - theta_o], counter-clockwise from the edge on +x; its edges belong to it.
* Star region S* = psi in [pi - theta_o, pi] plus O: it sees all of free space. Upper region
  U = (0, pi - theta_o), lower region L = (pi, 2 pi - theta_o). A pursuer in L is solved as the
  mirror image (reflection across the wedge bisector) of one in U.
* Holonomic players with speed bounds v_p, v_e, any ratio a = v_e / v_p > 0. The evader's
  reachable set is the disc of radius v_e t around e0; T*(p0, e0) is the longest time the
  pursuer can keep the whole disc visible (``math.inf``: it reaches S* first; 0: e0 hidden).
* Positions are (x, y) in this frame, angles in radians, `heading` is the unit vector of the
  pursuer's initial velocity. Inside S* the heading points at O (the paper's convention: any
  motion that stays in S* is optimal); at O itself and when the evader is hidden it is zero.

What `solve` does (pursuer in U; L by mirroring)
------------------------------------------------
1. Upper bound, valid for every path: at time t the pursuer is within v_p t of p0 and must be
   at polar angle >= c(t) (see `geometry`). The first t at which the disc of radius
   v_p t around p0 misses that cone is T_ub (closed form, `class1_alpha`); when it never
   misses it before the cone shrinks to S*, T_ub = inf (reach S*) or, if even S* is out of
   reach by then, T_ub = t_c: the time the cone shrinks to S* (the disc touches the far edge),
   or T_e = R_e / v_e when the disc reaches the corner first.
2. The straight run to the closest point of that cone attains T_ub when it keeps the disc
   visible all the way: "class1" (the paper's class 1: perpendicular to the terminal line) or
   "to_star" (the race to S*; time inf, or t_c when the evader's disc gets there first).
   This candidate is checked along the whole path, exactly (`visibility`: the first
   loss of sight of a straight run is a root of a quartic, found and bracketed, never
   sampled), never returned unchecked.
3. Otherwise class 2: stage 1 is a straight run that meets the terminal line l_t with equal
   angular speed (`junction_residual`; every root of the transcendental equation is found on
   a fine bracket grid and refined with Brent's method; each is checked for visibility along
   the segment); stage 2 rides l_t at full speed, turning inward as fast as matching the
   line's angular speed allows, until it can no longer match it (the tracking time), or until
   it reaches O or the line reaches S* (then the pursuer wins: time inf); by default
   (class2="exit") it may leave l_t on a straight tangent run at the best moment
   (`class2`). The best feasible root is kept.

Boundaries and rounding: T_e is compared as a time (`geometry.corner_time`), never
through v_e t / R_e, which may round to 1 - 1e-16 at T_e; every angular boundary (l_t, S*'s
rays, the hidden start) is decided with the one tolerance `geometry.ANGLE_TOL`.

Where the paper is silent or imprecise (and what this module does)
------------------------------------------------------------------
* The paper states the class-1 line is perpendicular to the terminal line; when the disc of
  reachable pursuer positions is caught first by S* itself being too far, the bound is the
  race instead; and when S* is nearer through O (pursuer more than pi/2 away from S*'s ray)
  the closest point of S* is O itself. Both are handled by step 1.
* The paper's class-2 stage 2 can also end in a pursuer win (the line l_t sweeps onto S*, or
  the pursuer reaches O, before the angular speeds part); the paper only describes the
  finite ending. Such cells are reported as "class2" with time inf.
* The paper picks the largest feasible stage-1 time T1 and rides l_t to the end; here the
  total time of every feasible root, each with its best exit, is computed and the largest
  total kept (the paper's Proposition 2 says the roots' choice coincides; computing both costs
  nothing and does not rely on it). ``class2="paper"`` gives the paper's literal rule.
* The paper's partition has an "obstacle" colour; `solve` raises ValueError for a player
  inside the obstacle, `solve_grid` (in `grid`) labels such cells "obstacle".
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from vistrack.policies.corner import geometry as geo
from vistrack.policies.corner.class2 import CLASS2_MODES, Class2Path, Game, best_exit, junction_roots, ride
from vistrack.policies.corner.geometry import ANGLE_TOL, STRATEGIES, validate_parameters
from vistrack.policies.corner.grid import GridSolution, solve_grid


@dataclass(frozen=True)
class Corner:
    """A convex obstacle corner in world coordinates and its map to the solver frame.

    Attributes:
        vertex: (2,) world position of the corner.
        edge0: unit direction of the edge that maps to polar angle 0.
        edge1: unit direction of the edge that maps to polar angle -wedge_angle.
    """

    vertex: np.ndarray
    edge0: np.ndarray
    edge1: np.ndarray
    _rot: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        v = _finite_vector(self.vertex, "vertex")
        e0 = _finite_vector(self.edge0, "edge0")
        e1 = _finite_vector(self.edge1, "edge1")
        if np.hypot(*e0) == 0 or np.hypot(*e1) == 0:
            raise ValueError("Corner edges must be non-zero vectors")
        e0, e1 = e0 / np.hypot(*e0), e1 / np.hypot(*e1)
        object.__setattr__(self, "vertex", v)
        object.__setattr__(self, "edge0", e0)
        object.__setattr__(self, "edge1", e1)
        if not 0.0 < self.wedge_angle < math.pi:
            raise ValueError(f"Corner at {v.tolist()} is not convex: obstacle angle {self.wedge_angle:.4f} "
                             "rad is not in (0, pi)")
        phi = math.atan2(e0[1], e0[0])
        c, s = math.cos(phi), math.sin(phi)
        object.__setattr__(self, "_rot", np.array([[c, s], [-s, c]]))  # world -> local rotation

    @property
    def wedge_angle(self) -> float:
        """Obstacle angle theta_o: from edge1 counter-clockwise to edge0."""
        e0, e1 = self.edge0, self.edge1
        return math.atan2(e1[0] * e0[1] - e1[1] * e0[0], e1 @ e0)

    @classmethod
    def from_polygon(cls, polygon: np.ndarray | Sequence[Sequence[float]], index: int) -> Corner:
        """The corner at vertex `index` of a simple polygon (either orientation).

        Raises:
            ValueError: if that vertex is reflex or degenerate (the paper ignores reflex vertices).
        """
        poly = np.asarray(polygon, dtype=np.float64)
        if poly.ndim != 2 or poly.shape[1] != 2 or len(poly) < 3:
            raise ValueError(f"polygon must be an (n>=3, 2) array, got shape {poly.shape}")
        x, y = poly[:, 0], poly[:, 1]
        ccw = float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))) > 0
        n = len(poly)
        v, prev, nxt = poly[index % n], poly[(index - 1) % n], poly[(index + 1) % n]
        if not ccw:
            prev, nxt = nxt, prev
        return cls(v, prev - v, nxt - v)

    def to_local(self, points: np.ndarray) -> np.ndarray:
        return (np.asarray(points, dtype=np.float64) - self.vertex) @ self._rot.T

    def to_world(self, points: np.ndarray) -> np.ndarray:
        return np.asarray(points, dtype=np.float64) @ self._rot + self.vertex

    def vec_to_local(self, vectors: np.ndarray) -> np.ndarray:
        return np.asarray(vectors, dtype=np.float64) @ self._rot.T

    def vec_to_world(self, vectors: np.ndarray) -> np.ndarray:
        return np.asarray(vectors, dtype=np.float64) @ self._rot


@dataclass(frozen=True)
class CornerSolution:
    """The optimal pursuer strategy for one start configuration (solver frame).

    Attributes:
        time: guaranteed tracking time T* in s (math.inf: pursuer wins; 0: hidden at start).
        strategy: one of STRATEGIES.
        heading: (2,) unit vector of the pursuer's initial velocity (zero if hidden or at O).
        switch_time: class 2's switching time T1 between the stages (nan otherwise).
        exit_time (property): class 2's time of leaving l_t for a straight run (nan if it rides
            l_t to the end, as in the paper).
        pursuer, evader: the start positions.
    """

    time: float
    strategy: str
    heading: np.ndarray
    switch_time: float
    pursuer: np.ndarray
    evader: np.ndarray
    _target: np.ndarray = field(repr=False)
    _v_p: float = field(repr=False)
    _stage2: Class2Path | None = field(default=None, repr=False)
    _mirror: np.ndarray | None = field(default=None, repr=False)

    def position(self, t: float) -> np.ndarray:
        """Pursuer position on the optimal trajectory at time t >= 0 (held at the end)."""
        if self._stage2 is not None and t >= self.switch_time:
            q = np.asarray(self._stage2(min(t, self._stage2.t_end)))
        else:
            p0 = self._canonical(self.pursuer)
            d = self._target - p0
            length = float(np.hypot(*d))
            frac = 1.0 if length == 0 else min(self._v_p * max(t, 0.0) / length, 1.0)
            q = p0 + frac * d
        return self._canonical(q)

    @property
    def exit_time(self) -> float:
        """Class 2: when the pursuer leaves l_t for its straight exit run (nan: no exit)."""
        if self._stage2 is not None and self._stage2.exits:
            return self._stage2.t_x
        return math.nan

    def end_time(self) -> float:
        """Time after which the trajectory is constant (or the tracking time if finite)."""
        if math.isfinite(self.time):
            return self.time
        if self._stage2 is not None:
            return self._stage2.t_end
        length = float(np.hypot(*(self._target - self._canonical(self.pursuer))))
        return length / self._v_p

    def trajectory(self, n: int = 200) -> tuple[np.ndarray, np.ndarray]:
        """(times (n,), positions (n, 2)) sampled on [0, end_time()]."""
        ts = np.linspace(0.0, self.end_time(), n)
        return ts, np.array([self.position(t) for t in ts])

    def _canonical(self, q: np.ndarray) -> np.ndarray:
        return q if self._mirror is None else self._mirror @ q


def _finite_vector(value: object, name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != (2,):
        raise ValueError(f"{name} must be a 2-vector (x, y), got shape {arr.shape}")
    geo.check_positions(arr, name)
    return arr


def solve(pursuer: Sequence[float] | np.ndarray, evader: Sequence[float] | np.ndarray, *,
          wedge_angle: float, v_p: float = 1.0, v_e: float, class2: str = "exit") -> CornerSolution:
    """Optimal tracking around the corner for one start configuration (see module doc).

    Args:
        pursuer: (x, y) start of the pursuer, solver frame.
        evader: (x, y) start of the evader, solver frame.
        wedge_angle: obstacle angle theta_o in (0, pi), radians.
        v_p: pursuer speed bound (> 0).
        v_e: evader speed bound (> 0).
        class2: "exit" (default: every stage-1 root, the best exit from the ride, the best total
            time) or "paper" (the paper's literal rule: the largest feasible switching time T1,
            then ride l_t until the angular speeds part). Classes 1 and the race are the same.

    Raises:
        ValueError: non-finite or mis-shaped positions, a player inside the obstacle, speeds <= 0,
            a wedge angle outside (0, pi), an unknown class2 mode. The message names the argument.
    """
    validate_parameters(wedge_angle, v_p, v_e)
    if class2 not in CLASS2_MODES:
        raise ValueError(f"class2 must be one of {CLASS2_MODES}, got {class2!r}")
    p = _finite_vector(pursuer, "pursuer")
    e = _finite_vector(evader, "evader")
    for name, q in (("pursuer", p), ("evader", e)):
        if geo.in_obstacle(q, wedge_angle):
            raise ValueError(f"{name} {q.tolist()} is inside the obstacle (wedge_angle={wedge_angle})")
    r_p, psi_p = geo.polar(p, wedge_angle)
    if geo.in_star(r_p, psi_p, wedge_angle):
        heading = -p / r_p if r_p > 0 else np.zeros(2)
        return CornerSolution(math.inf, "star", heading, math.nan, p, e, p.copy(), v_p)
    mirror = geo.mirror_matrix(wedge_angle) if psi_p > math.pi else None
    pc, ec = (p, e) if mirror is None else (mirror @ p, mirror @ e)
    time, strategy, target, switch, stage2 = _solve_canonical(pc, ec, wedge_angle, v_p, v_e, class2)
    d = target - pc
    norm = float(np.hypot(*d))
    heading = d / norm if norm > 0 and strategy != "hidden" else np.zeros(2)
    if mirror is not None:
        heading = mirror @ heading
    return CornerSolution(float(time), strategy, heading, float(switch), p, e, target, v_p, stage2, mirror)


def _solve_canonical(p0: np.ndarray, e0: np.ndarray, wedge_angle: float, v_p: float, v_e: float,
                     class2: str = "exit"):
    """Pursuer in U. Returns (time, strategy, stage-1 target, switch time, stage-2 info)."""
    r_p, psi_p = (float(x) for x in geo.polar(p0, wedge_angle))
    r_e, psi_e = (float(x) for x in geo.polar(e0, wedge_angle))
    alpha_p = psi_p + math.pi - psi_e
    if alpha_p < -ANGLE_TOL:
        return 0.0, "hidden", p0.copy(), math.nan, None
    alpha_p = max(alpha_p, 0.0)
    q_star, d_star = (np.asarray(x) for x in geo.star_target(np.float64(r_p), np.float64(psi_p), wedge_angle))
    if r_e == 0.0:  # the evader starts at the corner: only S* sees where it goes next
        return 0.0, "to_star", q_star, math.nan, None
    game = Game(psi_e, r_e, v_p, v_e, wedge_angle)
    t_e, t_c = game.t_e, game.t_c
    k = v_p * t_e
    alpha_end = min(2 * math.pi - wedge_angle - psi_e, geo.HALF_PI)
    a1 = float(geo.class1_alpha(np.float64(r_p), np.float64(alpha_p), np.float64(k)))
    if math.isfinite(a1) and a1 < alpha_end:
        bound, strategy = t_e * math.sin(a1), "class1"
        target = r_p * math.cos(a1 - alpha_p) * geo.unit(np.float64(psi_p + a1 - alpha_p))
        window = bound
    elif float(d_star) / v_p <= t_c:
        # The race is won: checked up to the arrival in S* (a tie at T_e is a win, the run ends in S*).
        bound, strategy, target, window = math.inf, "to_star", q_star, float(d_star) / v_p
    else:  # the race is lost: not in S* when the sweep reaches S*'s ray (t_c) or the disc O (t_c = T_e)
        bound, strategy, target, window = t_c, "to_star", q_star, t_c
    if game.keeps_sight(p0, target, 0.0, window):
        return bound, strategy, target, math.nan, None
    if strategy == "to_star" and not game.saturates and math.isfinite(bound):
        # The race is lost (S* is out of reach by T_e) but the straight run to S* loses sight
        # earlier: any run that keeps the disc visible until T_e is optimal. The run
        # perpendicular to the last terminal line (polar angle psi_e - pi/2) is one when it works.
        delta = psi_e - geo.HALF_PI - psi_p
        foot = r_p * math.cos(delta) * geo.unit(np.float64(psi_e - geo.HALF_PI))
        if 0 < delta <= geo.HALF_PI and game.keeps_sight(p0, foot, 0.0, window):
            return bound, "class1", foot, math.nan, None
    best: tuple | None = None
    for alpha1 in junction_roots(alpha_p, k / r_p, alpha_end):
        t1 = t_e * math.sin(alpha1)
        a_pt = geo.junction_point(np.float64(r_p), np.float64(psi_p), np.float64(alpha1), np.float64(alpha_p))
        if not game.keeps_sight(p0, a_pt, 0.0, t1):
            continue
        t_ride, wins, pos = ride(game, t1, float(np.hypot(*a_pt)))
        if wins:
            total, path = math.inf, Class2Path(t1, t_ride, pos, None, v_p)
        elif class2 == "paper":
            total, path = t_ride, Class2Path(t1, t_ride, pos, None, v_p)
        else:
            total, t_x, exit_target = best_exit(game, t1, t_ride, pos)
            path = Class2Path(t1, t_x, pos, exit_target, v_p)
        if class2 == "paper":  # the largest feasible T1 (roots come largest first)
            best = (total, a_pt, t1, path)
            break
        if best is None or total > best[0]:
            best = (total, a_pt, t1, path)
    if best is None:
        raise RuntimeError(f"no feasible corner strategy found for pursuer {p0.tolist()} evader {e0.tolist()} "
                           f"wedge_angle={wedge_angle} v_p={v_p} v_e={v_e}; please report this configuration")
    total, a_pt, t1, path = best
    return total, "class2", np.asarray(a_pt), t1, path


__all__ = ["STRATEGIES", "Corner", "CornerSolution", "GridSolution", "solve", "solve_grid"]
