"""Independent numerical reference for the corner tracking game (tests only; never imports the solver).

Nothing here uses the paper's class 1 / class 2 equations or its switching-time equation, nor
``vistrack.policies.corner``. Frame and game: see ``corner_reference_geometry`` (vertex O at the origin, wedge
between polar angles -theta_o and 0, free angles psi in [0, 2 pi - theta_o]). Star region S* = {pi - theta_o
<= psi <= pi} plus O, upper region U = [0, pi - theta_o), lower region L = (pi, 2 pi - theta_o]. T*(p0, e0)
is the supremum over pursuer paths (speed <= v_p, in free space) of the first time the pursuer fails to see
the evader's whole reachable set; ``math.inf`` once the pursuer can be in S* (it then sees all free space
forever), 0 if e0 is hidden.

Reduction (checked against direct sampling in test_corner_reference.py). A pursuer p in U (polar angle
psi_p) sees a free point q iff psi_q <= psi_p + pi: the segment p-q sweeps the polar angles of the shorter
arc between psi_p and psi_q, which avoids (-theta_o, 0) exactly when psi_q <= psi_p + pi < 2 pi - theta_o.
For t < T_c = R_e / v_e the reachable set spans the polar angles [max(psi_e - alpha, 0), min(psi_e + alpha,
2 pi - theta_o)], alpha = asin(v_e t / R_e) (the disc's tangents from O; an edge caps the range; what a disc
pokes through a thin wedge is not reachable), so p sees all of it iff psi_p >= c_U(t) = min(psi_e + alpha,
2 pi - theta_o) - pi. After T_c the set holds a free neighbourhood of O, visible only from S*: c_U = pi -
theta_o. Mirror image for L: psi_p <= c_L(t) = max(psi_e - alpha, 0) + pi, then pi. So the feasible set is
F(t) = {c_U(t) <= psi <= c_L(t)} (with O) and it only shrinks; a point at polar angle psi may be occupied
until its deadline D(psi) = sup{t : c_U(t) <= psi} = T_c sin(psi + pi - psi_e), clipped to [0, T_c] (in U).

Method: the convex reachable set. A pursuer in U can leave the closed upper half-plane H = {psi in [0, pi]}
only through S*, where it has won, so it suffices to follow R(t) = {p(t) : p feasible on [0, t]} within H.
F(t) ∩ H is the sector {max(c_U, 0) <= psi <= pi} (angle <= pi, convex), hence R(t) is convex: a convex
combination of two feasible paths is a feasible path. (L: the half-plane psi in [pi - theta_o, 2 pi -
theta_o], in its own rotated frame, not by mirroring.) On a grid t_k = T_c sin(alpha_k), alpha_k uniform
(bounded steps of both t and c), two convex polygons bracket R(t_k):
  inner  I_{k+1} = ((I_k ∩ F(t_{k+1})) ⊕ v_p dt B_in) ∩ F(t_{k+1}), B_in an inscribed 192-gon: exactly the
         reachable set of the stricter game whose constraint is F(t_{k+1}) on (t_k, t_{k+1}] (a straight
         segment between points of the convex F(t_{k+1}) stays in it), so every point of I_k is reachable;
  outer  O_{k+1} = (O_k ⊕ v_p dt B_out) ∩ F(t_{k+1}), B_out a circumscribed 192-gon: contains R(t_{k+1}).
Hence lower = max_k D(I_k) (go to the best vertex of some I_k, wait there), and upper = D(O_k ⊕ v_p dt B_out)
for the last non-empty O_k (every path alive on [t_k, t_{k+1}] is in that set), or T_c if O survives to
T_c. The answer is certainly infinite when some I_k meets S*, possibly so when only O_k does (then it is
``ambiguous``, after a retry with 4x the steps). Coarse outer passes first cut the grid to [0, just past
an upper bound], so the steps go where the game is decided; ``time`` extrapolates the inner bound, which
converges to first order in dt (it rides the constraint one step early), from n and n/2 steps.

Accuracy, measured by refinement against 8192 steps on 60+ random configurations (wedges 30-150 deg,
a = v_e / v_p in [0.3, 1.5], |p0|, |e0| in [0.5, 5], U and L): where the constraint binds before T_c the
estimate moves by at most 0.35% / 0.13% / 0.045% at 512 / 1024 (default) / 2048 steps, on unscreened
configurations by at most 0.06% / 0.035%; finite vs infinite never flipped. The certified bracket is
usually < 0.1% wide, at worst ~2% at 1024 steps (long rides along the constraint). About 0.1-0.5 s per
configuration on one core at 1024 steps. Limits: first-order convergence of the lower bound; the
polygons shift both bounds by ~1e-4 relative; near-tie races are flagged ``ambiguous``, not resolved.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tests.policies.corner_reference_geometry import (
    PathCheck,
    check_wedge_angle,
    free_polar_angle,
    in_obstacle,
    path_survival_time,
    segment_blocked,
)
from tests.policies.corner_reference_polygons import clip, edges, minkowski, project

__all__ = [
    "PathCheck",
    "ReferenceResult",
    "constraint_angle",
    "deadline",
    "path_survival_time",
    "reference_bounds",
    "reference_path",
    "reference_time",
    "region",
]

_EPS = 1e-12
_COARSE = 64  # steps of the grid-shrinking outer passes
_COARSE_SIDES, _SIDES = 96, 192  # sides of the disc polygons (coarse passes, fine runs)


@dataclass(frozen=True)
class ReferenceResult:
    """Bracket of T* from :func:`reference_bounds`.

    Attributes:
        lower: a tracking time some pursuer path achieves (``inf``: a path reaches S* in time).
        upper: no pursuer path tracks longer (``inf``: the outer set reached S*).
        time: the estimate: ``inf`` if ``lower`` is, else the inner bound extrapolated to zero step
            (Richardson, from ``resolution`` and half of it) and clipped to [lower, upper].
        ambiguous: the finite/infinite classification is not certain, or flips when v_p changes by the
            relative ``margin`` (near-boundary case).
        region: "U", "L" or "star" (where the pursuer starts).
    """

    lower: float
    upper: float
    time: float
    ambiguous: bool
    region: str


def region(p: np.ndarray, wedge_angle: float) -> str:
    """'star', 'U' or 'L' for a free point (O counts as star)."""
    p = np.asarray(p, dtype=float)
    if float(np.hypot(*p)) == 0.0:
        return "star"
    psi = float(free_polar_angle(p, wedge_angle))
    if psi < math.pi - wedge_angle - _EPS:
        return "U"
    return "L" if psi > math.pi + _EPS else "star"


def _constraint_from_alpha(alpha: np.ndarray, psi_e: float, wedge_angle: float, side: str) -> np.ndarray:
    """c_U or c_L as a function of the disc's half-angle alpha = asin(v_e t / R_e) in [0, pi/2]."""
    if side == "U":
        return np.minimum(psi_e + alpha, 2.0 * math.pi - wedge_angle) - math.pi
    return np.maximum(psi_e - alpha, 0.0) + math.pi


def constraint_angle(t: float, e0: np.ndarray, *, wedge_angle: float, v_e: float, side: str) -> float:
    """c_U(t) (side "U": p in U sees all iff psi_p >= c_U) or c_L(t) (side "L": iff psi_p <= c_L)."""
    e0 = np.asarray(e0, dtype=float)
    re = float(np.hypot(*e0))
    psi_e = float(free_polar_angle(e0, wedge_angle)) if re > 0.0 else 0.0
    if re == 0.0 and t <= 0.0:  # the evader is the point O, seen from everywhere
        return -math.inf if side == "U" else math.inf
    if v_e * t > re * (1.0 + _EPS):  # the corner is reachable (at t = T_c itself only O is)
        return math.pi - wedge_angle if side == "U" else math.pi
    alpha = math.asin(min(v_e * t / re, 1.0))
    return float(_constraint_from_alpha(np.float64(alpha), psi_e, wedge_angle, side))


def deadline(psi: np.ndarray, e0: np.ndarray, *, wedge_angle: float, v_e: float, side: str) -> np.ndarray:
    """D(psi): the last time a pursuer at free polar angle psi (in U for "U", in L for "L") sees all.

    Inverts the reduction: in U, c_U(t) <= psi iff alpha(t) <= psi + pi - psi_e (the cap 2 pi - theta_o of
    c_U never binds below pi - theta_o). 0 if infeasible at t = 0, at most T_c; ``inf`` inside S*.
    """
    psi = np.asarray(psi, dtype=float)
    re = float(np.hypot(*np.asarray(e0, dtype=float)))
    psi_e = float(free_polar_angle(e0, wedge_angle)) if re > 0.0 else 0.0
    tc = re / v_e
    slack = psi + math.pi - psi_e if side == "U" else psi_e + math.pi - psi
    out = tc * np.sin(np.clip(slack, 0.0, 0.5 * math.pi))
    out = np.where(slack < 0.0, 0.0, out)
    star = psi >= math.pi - wedge_angle if side == "U" else psi <= math.pi
    return np.where(star, math.inf, out)


@dataclass(frozen=True)
class _Game:
    """One configuration in the local frame of the pursuer's side (relevant half-plane y >= 0)."""

    p0: np.ndarray  # pursuer start, local frame
    side: str  # "U" or "L"
    rot: float  # world polar angle of the local +x axis
    psi_e: float
    tc: float  # R_e / v_e
    wedge_angle: float

    def progress_values(self, v: np.ndarray) -> np.ndarray:
        """Progress towards S* of each vertex: local polar angle in U, minus it in L."""
        a = np.arctan2(np.maximum(v[:, 1], 0.0), v[:, 0])
        return a if self.side == "U" else -a

    def progress(self, v: np.ndarray) -> float:
        """Local polar angle of the vertex furthest towards S* (max in U, min in L)."""
        a = np.arctan2(np.maximum(v[:, 1], 0.0), v[:, 0])
        return float(a.max()) if self.side == "U" else float(a.min())

    def reached(self, a: float) -> bool:
        """Whether the local polar angle a lies in S*."""
        return a >= math.pi - self.wedge_angle if self.side == "U" else a <= self.wedge_angle

    def deadline(self, a: float) -> float:
        """Deadline of a non-star point at local polar angle a (see :func:`deadline`)."""
        world = a + self.rot
        slack = world + math.pi - self.psi_e if self.side == "U" else self.psi_e + math.pi - world
        return 0.0 if slack < 0.0 else self.tc * math.sin(min(slack, 0.5 * math.pi))


def _propagate(
    game: _Game, v_p: float, steps: int, alpha_end: float, outer: bool, sides: int, record: list | None = None
) -> tuple[float, bool, float]:
    """Inner (outer=False) or outer recursion on t_k = T_c sin(alpha_k), alpha_k uniform in [0, alpha_end].

    Returns (bound, reached_star, death): death is the first grid time at which the set is empty (inf if
    never). If the set survives to the last grid time, the bound is T_c when alpha_end = pi/2 (every path
    not in S* fails right after T_c) and the last grid time otherwise (the caller truncates the grid only
    beyond a known upper bound, which it keeps). ``record`` (inner only) receives the grid times, the
    polygons I_k ∩ F(t_{k+1}) that each step dilates, and the best polygon with its step index.
    """
    phi = np.linspace(0.0, 2.0 * math.pi, sides, endpoint=False) + math.pi / sides
    unit = np.stack([np.cos(phi), np.sin(phi)], axis=1) / (math.cos(math.pi / sides) if outer else 1.0)
    half = np.array([0.0, 1.0])
    alpha = np.linspace(0.0, alpha_end, steps + 1)
    times = game.tc * np.sin(alpha)
    cons = np.clip(
        _constraint_from_alpha(alpha, game.psi_e, game.wedge_angle, game.side) - game.rot, 0, math.pi
    )
    sign = 1.0 if game.side == "U" else -1.0  # keep local angles >= c in U, <= c in L
    normals = sign * np.stack([-np.sin(cons), np.cos(cons)], axis=1)
    poly = game.p0[None, :]
    best = game.deadline(game.progress(poly))
    s_unit, e_unit, a_unit = edges(unit)
    if record is not None:
        record[:] = [times, [], (0, poly)]
    result = None
    for k in range(steps):
        rho = v_p * (times[k + 1] - times[k])
        disc = (rho * s_unit, rho * e_unit, a_unit)
        if not outer:
            poly = clip(clip(poly, half), normals[k + 1])
            if len(poly) == 0:
                result = best, False, float(times[k + 1])
                break
            if record is not None:
                record[1].append(poly)
        grown = clip(minkowski(poly, disc), half)
        a_grown = game.progress(grown)
        poly = clip(grown, normals[k + 1])
        if len(poly) == 0:
            result = (game.deadline(a_grown) if outer else best), False, float(times[k + 1])
            break
        a = game.progress(poly)
        if game.reached(a) or game.deadline(a) > best:
            best = math.inf if game.reached(a) else game.deadline(a)
            if record is not None:
                record[2] = (k + 1, poly)
        if math.isinf(best):
            return math.inf, True, math.inf
    if result is None:
        end = game.tc if alpha_end >= 0.5 * math.pi else float(times[-1])
        result = (end if outer else max(best, end)), False, math.inf
    return result


def _check(p0, e0, wedge_angle, v_p, v_e):
    wedge_angle = check_wedge_angle(wedge_angle)
    out = []
    for name, v in (("p0", p0), ("e0", e0)):
        a = np.asarray(v, dtype=float)
        if a.shape != (2,) or not np.isfinite(a).all():
            raise ValueError(f"{name} must be a finite (x, y) point, got {v!r}")
        if in_obstacle(a, wedge_angle):
            raise ValueError(f"{name} lies inside the obstacle: {v!r}")
        out.append(a)
    for name, s in (("v_p", v_p), ("v_e", v_e)):
        if not (math.isfinite(s) and s > 0.0):
            raise ValueError(f"{name} must be positive and finite, got {s!r}")
    return out[0], out[1], wedge_angle


def _setup(p0, e0, wedge_angle, v_p, v_e, resolution) -> tuple[str, _Game | None, float]:
    """Validate; return (region, game, trivial answer): game is None when the answer is trivial."""
    p0, e0, wedge_angle = _check(p0, e0, wedge_angle, v_p, v_e)
    if int(resolution) < 2 * _COARSE + 2:
        raise ValueError(f"resolution must be >= {2 * _COARSE + 2}, got {resolution!r}")
    side = region(p0, wedge_angle)
    if side == "star":
        return side, None, math.inf
    re = float(np.hypot(*e0))
    if re == 0.0 or segment_blocked(p0, e0, wedge_angle):
        return side, None, 0.0
    rot = 0.0 if side == "U" else math.pi - wedge_angle
    c, s = math.cos(rot), math.sin(rot)
    local = np.array([c * p0[0] + s * p0[1], max(-s * p0[0] + c * p0[1], 0.0)])
    return side, _Game(local, side, rot, float(free_polar_angle(e0, wedge_angle)), re / v_e, wedge_angle), 0.0


def _grid_end(game: _Game, v_p: float) -> tuple[float, float, bool]:
    """Coarse outer passes: (alpha_end for the fine grid, a valid upper bound, outer reached S*)."""
    alpha_end, upper = 0.5 * math.pi, game.tc
    for _ in range(4):  # each pass's bound is valid; shrink the grid to just past its death time
        ub, star, death = _propagate(game, v_p, _COARSE, alpha_end, True, _COARSE_SIDES)
        if star:
            return 0.5 * math.pi, math.inf, True
        upper = min(upper, ub)
        if math.isinf(death):
            break
        new_end = min(alpha_end, math.asin(min(death / game.tc, 1.0)) + alpha_end / _COARSE)
        shrink = new_end < 0.7 * alpha_end
        alpha_end = new_end
        if not shrink:
            break
    return alpha_end, upper, False


def reference_bounds(
    p0: np.ndarray,
    e0: np.ndarray,
    *,
    wedge_angle: float,
    v_p: float = 1.0,
    v_e: float,
    resolution: int = 1024,
    margin: float = 0.005,
) -> ReferenceResult:
    """Bracket T*(p0, e0) by the inner/outer reachable-set recursion (module docstring).

    A few coarse outer passes (64 steps) first shrink the time grid to [0, just past an upper bound of
    T*], so the ``resolution`` fine steps are spent where the game is decided.

    Args:
        p0: pursuer start (x, y), corner frame.
        e0: evader start (x, y), corner frame.
        wedge_angle: theta_o in (0, pi).
        v_p: pursuer's maximum speed.
        v_e: evader's maximum speed.
        resolution: number of fine time steps (>= 130); the disc polygons have 192 sides.
        margin: relative change of v_p under which the finite/infinite verdict must hold, else
            ``ambiguous`` (costs one extra recursion; 0 disables the check).

    Returns:
        A :class:`ReferenceResult`.

    Raises:
        ValueError: naming the argument for non-finite or obstacle positions, non-positive speeds, a wedge
            angle outside (0, pi), resolution < 130 or a margin outside [0, 1).
    """
    if not 0.0 <= margin < 1.0:
        raise ValueError(f"margin must lie in [0, 1), got {margin!r}")
    side, game, trivial = _setup(p0, e0, wedge_angle, v_p, v_e, resolution)
    if game is None:
        return ReferenceResult(trivial, trivial, trivial, False, side)
    steps = int(resolution)

    def run(speed: float, n: int, alpha_end: float, outer: bool) -> tuple[float, bool, float]:
        return _propagate(game, speed, n, alpha_end, outer, _COARSE_SIDES if n == _COARSE else _SIDES)

    def inner_reaches_star(speed: float) -> tuple[float, bool]:
        """Inner bound on the full grid; retried with 4x the steps before giving up on S*."""
        bound, star, _ = run(speed, steps, 0.5 * math.pi, False)
        if not star:
            finer, star, _ = run(speed, 4 * steps, 0.5 * math.pi, False)
            bound = max(bound, finer)
        return bound, star

    alpha_end, upper, outer_star = _grid_end(game, v_p)
    lower, inner_star, _ = run(v_p, steps, alpha_end, False)
    if outer_star and not inner_star:  # possibly infinite: refine the inner set before calling it ambiguous
        lower, inner_star = inner_reaches_star(v_p)
    if inner_star:
        lower = upper = estimate = math.inf
    else:
        ub, outer_star, _ = run(v_p, steps, alpha_end, True)
        upper = math.inf if outer_star else min(upper, ub)
        # the inner bound converges to first order in the step: extrapolate from half the steps
        coarse_lower = run(v_p, steps // 2, alpha_end, False)[0]
        estimate = min(max(2.0 * lower - coarse_lower, lower), upper)
    ambiguous = outer_star and not inner_star
    if margin > 0.0 and not ambiguous:
        if inner_star:  # still infinite with a slower pursuer?
            ambiguous = not inner_reaches_star(v_p * (1.0 - margin))[1]
        else:  # still finite with a faster pursuer? (a coarse outer pass settles most cases)
            faster = v_p * (1.0 + margin)
            ambiguous = _grid_end(game, faster)[2] and run(faster, steps, 0.5 * math.pi, True)[1]
    return ReferenceResult(lower, upper, estimate, ambiguous, side)


def reference_path(
    p0: np.ndarray,
    e0: np.ndarray,
    *,
    wedge_angle: float,
    v_p: float = 1.0,
    v_e: float,
    resolution: int = 1024,
) -> tuple[np.ndarray, np.ndarray]:
    """A pursuer trajectory that achieves :func:`reference_bounds`' ``lower`` (times (K,), points (K, 2)).

    Backtracks the inner recursion from its best vertex (each point is the nearest point of the previous
    step's dilated polygon, so every segment is at most v_p dt long and lies in a convex feasible set), then
    waits there until that point's deadline (or, in S*, forever: the path just ends there). Check it with
    ``path_survival_time``. Trivial cases (hidden, star) return the single start point.
    """
    _, game, _ = _setup(p0, e0, wedge_angle, v_p, v_e, resolution)
    start = np.asarray(p0, dtype=float)
    if game is None:
        return np.zeros(1), start[None, :]
    alpha_end = _grid_end(game, v_p)[0]
    record: list = []
    _propagate(game, v_p, int(resolution), alpha_end, False, _SIDES, record)
    times, dilated, (k_best, poly) = record
    x = poly[np.argmax(game.progress_values(poly))] if k_best > 0 else game.p0
    pts = [x]
    for j in range(k_best - 1, -1, -1):
        x = project(dilated[j], x)
        pts.append(x)
    local = np.array(pts[::-1])
    local[0] = game.p0
    c, s = math.cos(game.rot), math.sin(game.rot)
    world = np.stack([c * local[:, 0] - s * local[:, 1], s * local[:, 0] + c * local[:, 1]], axis=1)
    world[0] = start
    t = times[: k_best + 1].copy()
    wait = game.deadline(float(game.progress(local[-1:])))
    if not game.reached(game.progress(local[-1:])) and wait > t[-1]:
        t = np.append(t, wait)
        world = np.vstack([world, world[-1]])
    return t, world


def reference_time(p0: np.ndarray, e0: np.ndarray, **kwargs) -> float:
    """The reference estimate of T* (``inf`` for a pursuer win); keyword arguments as
    :func:`reference_bounds` (``margin`` is fixed at 0: no ambiguity check)."""
    return reference_bounds(p0, e0, margin=0.0, **kwargs).time
