"""Geometry of the corner game shared by the scalar solver and the vectorised grid solver.

Frame (used by the whole project, see `vistrack.policies.corner`): the obstacle is the
convex wedge with vertex at the origin O between polar angles -theta_o and 0; free space
is psi in [0, 2 pi - theta_o] counter-clockwise from the edge on +x. The star region is
S* = {psi in [pi - theta_o, pi]} plus O; the upper region U = (0, pi - theta_o), the lower
region L = (pi, 2 pi - theta_o).

Every function here works on the "canonical" problem: the pursuer in U (a pursuer in L is
mirrored first with `mirror`, the reflection across the wedge's bisector, which swaps U and
L and maps the free space and S* onto themselves).

Reduced variables of the canonical problem (all arrays broadcast):
    k       = v_p R_e / v_e: the distance the pursuer covers by the time T_e = R_e / v_e at
              which the evader's reachable disc reaches the corner.
    alpha   = asin(v_e t / R_e): half the angle the disc subtends at O; time is t = T_e sin(alpha).
    alpha_p = psi_p + pi - psi_e: how far the disc's far tangent l_t (polar angle psi_e + alpha)
              must turn before the opposite ray (angle psi_e + alpha - pi) reaches the pursuer.
    alpha_s = 2 pi - theta_o - psi_e: alpha at which the disc touches the far edge; from then on
              only S* sees the whole disc ("saturation").
The pursuer keeps the disc visible iff psi_p(t) >= c(t) := min(psi_e + alpha, 2 pi - theta_o) - pi
(for t <= T_e, alpha = pi/2 at T_e itself; afterwards it must be in S*).

Tolerance, stated once: every decision about a boundary of the game (the terminal line l_t,
S*'s rays, the hidden start) accepts an angular error of ANGLE_TOL: a pursuer within ANGLE_TOL
of the line still sees the disc, one within ANGLE_TOL of S*'s ray is in S*. Times are never
compared through a rounded ratio: "the disc has reached O" is t >= corner_time(R_e, v_e), the
same expression every module uses for T_e (v_e T_e / R_e itself may round to 1 - 1e-16).
"""

from __future__ import annotations

import math
from typing import cast

import numpy as np

from vistrack.envs.params import MAX_MAGNITUDE, magnitude_problem, out_of_domain

Floats = np.ndarray | float
"""A float array or a scalar (numpy float64 included): the helpers here are vectorised."""

STRATEGIES = ("star", "to_star", "class1", "class2", "hidden", "obstacle")
"""The six categories of the paper's strategy partition, in the paper's order."""

TWO_PI = 2.0 * np.pi
HALF_PI = 0.5 * np.pi
ANGLE_TOL = 1e-9
"""rad: the one tolerance of the game's boundaries (module docstring)."""


def corner_time(r_e: Floats, v_e: Floats) -> Floats:
    """T_e = R_e / v_e, when the evader's reachable disc reaches O (one expression everywhere)."""
    return r_e / v_e


def polar(points: np.ndarray, wedge_angle: Floats) -> tuple[np.ndarray, np.ndarray]:
    """Radius and polar angle in [0, 2 pi) of (..., 2) points."""
    p = np.asarray(points, dtype=np.float64)
    r = np.hypot(p[..., 0], p[..., 1])
    psi = np.mod(np.arctan2(p[..., 1], p[..., 0]), TWO_PI)
    # A point on the +x edge computed as 2 pi - 1e-17 belongs to the edge, not the obstacle.
    psi = np.where(TWO_PI - psi < 1e-12, 0.0, psi)
    return r, psi


def in_obstacle(points: np.ndarray, wedge_angle: Floats) -> np.ndarray:
    """True where a point lies strictly inside the wedge obstacle."""
    r, psi = polar(points, wedge_angle)
    return (r > 0.0) & (psi > TWO_PI - wedge_angle + 1e-12)


def mirror_matrix(wedge_angle: float) -> np.ndarray:
    """Reflection across the wedge's bisector (polar angle pi - theta_o/2); its own inverse."""
    c, s = np.cos(wedge_angle), np.sin(wedge_angle)
    return np.array([[c, -s], [-s, -c]])


def mirror_rows(points: np.ndarray, wedge_angle: np.ndarray) -> np.ndarray:
    """`mirror_matrix` applied to each row of (N, 2) points, row i with wedge_angle[i] ((N,) or a float):
    (c x - s y, -s x - c y), written out so that every row's arithmetic is the same whatever the batch."""
    c, s = np.cos(wedge_angle), np.sin(wedge_angle)
    x, y = points[:, 0], points[:, 1]
    return np.stack([c * x - s * y, -s * x - c * y], axis=1)


def in_star(r: Floats, psi: Floats, wedge_angle: Floats) -> np.ndarray:
    """S* (up to ANGLE_TOL on either ray) or O."""
    return cast(np.ndarray, (r == 0.0) | ((psi >= np.pi - wedge_angle - ANGLE_TOL) & (psi <= np.pi + ANGLE_TOL)))


def sweep_angle(alpha: Floats, psi_e: Floats, wedge_angle: Floats) -> np.ndarray:
    """c(alpha): the polar angle the canonical pursuer must stay at or above."""
    return np.minimum(psi_e + alpha, TWO_PI - wedge_angle) - np.pi


def unit(angle: Floats) -> np.ndarray:
    return np.stack([np.cos(angle), np.sin(angle)], axis=-1)


def star_target(r_p: Floats, psi_p: Floats, wedge_angle: Floats) -> tuple[np.ndarray, np.ndarray]:
    """Closest point of S* to a canonical pursuer and its distance."""
    delta = np.pi - wedge_angle - psi_p
    foot = (r_p * np.cos(delta))[..., None] * unit(np.broadcast_to(np.pi - wedge_angle, np.shape(delta)))
    near = np.asarray(delta <= HALF_PI)
    point = np.where(near[..., None], foot, 0.0)
    dist = np.where(near, r_p * np.sin(delta), r_p)
    return point, dist


def class1_alpha(r_p: Floats, alpha_p: Floats, k: Floats) -> np.ndarray:
    """Upper bound on survival ignoring the path constraint (the paper's class 1 terminal time).

    The pursuer at time t lies in the disc of radius v_p t around p0; the ray at angle c(t)
    catches that whole disc when R_p sin(alpha - alpha_p) > k sin(alpha), i.e. when
    A sin(alpha) + B cos(alpha) < 0 with A = k - R_p cos(alpha_p), B = R_p sin(alpha_p).
    Returns the first such alpha in (0, pi/2), or nan when the ray never catches the disc
    before the evader reaches the corner.
    """
    a = k - r_p * np.cos(alpha_p)
    b = r_p * np.sin(alpha_p)
    with np.errstate(invalid="ignore"):
        root = np.arctan2(b, -a)
    return np.where((a < 0.0) & (root < HALF_PI), root, np.nan)


def junction_residual(alpha: Floats, alpha_p: Floats, lam: Floats) -> np.ndarray:
    """G(alpha) = 0 <=> a straight run at full speed meets the ray c(t) with equal angular speed.

    Stage 1 of the paper's class 2. With delta = alpha - alpha_p, the meeting point A on the ray
    has radius rho = R_p sin(delta) cot(alpha) (equal angular speeds, independent of the speeds),
    and |p0 A|^2 = R_p^2 [sin^2 delta + sin^2 alpha_p / sin^2 alpha] must equal (v_p t)^2 =
    (k sin alpha)^2. Divided by R_p^2 (lam = k / R_p).
    """
    s = np.sin(alpha)
    return (lam * s) ** 2 - np.sin(alpha - alpha_p) ** 2 - (np.sin(alpha_p) / s) ** 2


def junction_point(r_p: Floats, psi_p: Floats, alpha: Floats, alpha_p: Floats) -> np.ndarray:
    """The meeting point A of stage 1 (see `junction_residual`)."""
    delta = alpha - alpha_p
    with np.errstate(invalid="ignore", divide="ignore"):
        # delta = 0 (collinear start, see class2.junction_roots): the junction is p0 itself.
        rho = np.where(delta > 1e-12, r_p * np.sin(delta) / np.tan(alpha), r_p)
    return rho[..., None] * unit(psi_p + delta)


def sweep_at(t: Floats, psi_e: Floats, r_e: Floats, v_e: Floats,
             wedge_angle: Floats) -> np.ndarray:
    """c(t) in absolute time; strictly after T_e (the disc holds a neighbourhood of O) S*'s ray."""
    s = np.clip(v_e * t / r_e, 0.0, 1.0)
    c = sweep_angle(np.arcsin(s), psi_e, wedge_angle)
    return np.where(t > corner_time(r_e, v_e), np.pi - wedge_angle, c)


def canonical_angle(points: np.ndarray) -> np.ndarray:
    """Polar angle of points on canonical paths (which stay in [0, pi]); O counts as inside S*."""
    psi = np.arctan2(points[..., 1], points[..., 0])
    psi = np.where(psi < -HALF_PI, psi + TWO_PI, psi)
    return np.where(np.hypot(points[..., 0], points[..., 1]) < 1e-12, np.pi, psi)


def check_positions(arr: np.ndarray, name: str) -> None:
    """ValueError naming `name` (and the row, for several points) if a coordinate is not finite or
    exceeds MAX_MAGNITUDE in magnitude (`vistrack.envs.params.MAX_MAGNITUDE`)."""
    rows = arr.reshape(-1, 2) if arr.size else arr.reshape(0, 2)
    bad = ~np.all(np.isfinite(rows), axis=1)
    if bad.any():
        i = int(np.argmax(bad))
        raise ValueError(f"{name}{f'[{i}]' if arr.ndim == 2 else ''} must be finite, got {rows[i].tolist()}")
    if out_of_domain(rows):
        i = int(np.argmax(np.abs(rows).max(axis=1)))
        raise ValueError(f"{name}{f'[{i}]' if arr.ndim == 2 else ''} must be at most {MAX_MAGNITUDE:g} in magnitude, "
                         f"got {rows[i].tolist()}")


def validate_parameters(wedge_angle: float, v_p: float, v_e: float) -> None:
    """Raise ValueError naming the first bad parameter."""
    for name, value in (("wedge_angle", wedge_angle), ("v_p", v_p), ("v_e", v_e)):
        if not isinstance(value, (int, float, np.floating, np.integer)) or not math.isfinite(value):
            raise ValueError(f"{name} must be a finite number, got {value!r}")
    if not 0.0 < wedge_angle < math.pi:
        raise ValueError(f"wedge_angle must be in (0, pi) radians, got {wedge_angle!r}")
    if v_p <= 0:
        raise ValueError(f"v_p must be > 0, got {v_p!r}")
    if v_e <= 0:
        raise ValueError(f"v_e must be > 0, got {v_e!r}")
    for name, value in (("v_p", v_p), ("v_e", v_e)):
        problem = magnitude_problem(float(value))
        if problem:  # outside the arithmetic's domain (vistrack.envs.params.MAX_MAGNITUDE)
            raise ValueError(f"{name} {problem}")
