"""Direct geometry of the corner game, for the tests: line of sight, the evader's reachable set, path checks.

Nothing here uses the paper's formulas (nor ``vistrack.policies.corner``); visibility is decided segment by
segment against the obstacle, and the evader's reachable set is sampled point by point.

Frame (the corner solver's frame): the obstacle is the open convex wedge W with vertex at the origin O and
edges along polar angle 0 (the +x axis) and polar angle -theta_o, theta_o = ``wedge_angle`` in (0, pi). The
free space is the closed complement of W: polar angle psi in [0, 2 pi - theta_o], plus O. Two free points see
each other iff the segment between them does not meet W (grazing an edge or passing through O is visible).

Evader's reachable set at time t (radius r = v_e t, R_e = |e0|): the free points whose shortest free path from
e0 is at most r. For r < R_e these are the points q of the disc |q - e0| <= r for which the segment e0-q stays
free (a shortest path around a convex wedge bends only at its vertex O, which is at least R_e away). In
particular, when the disc pokes through a thin wedge (theta_o < pi/2) the part beyond the wedge is *not*
reachable. For r >= R_e the set also holds the free points within r - R_e of O, i.e. a neighbourhood of the
corner on both sides of the obstacle.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

_TOL = 1e-12  # relative tolerance of the geometric predicates (grazing counts as visible)


def check_wedge_angle(wedge_angle: float) -> float:
    """Return ``wedge_angle`` as a float after checking it lies in (0, pi).

    Raises:
        ValueError: naming ``wedge_angle`` when it is not finite or outside (0, pi).
    """
    w = float(wedge_angle)
    if not (math.isfinite(w) and 0.0 < w < math.pi):
        raise ValueError(f"wedge_angle must lie in (0, pi), got {wedge_angle!r}")
    return w


def _edge_margins(pts: np.ndarray, wedge_angle: float) -> tuple[np.ndarray, np.ndarray]:
    """Signed distances of points to the two edge lines, both positive inside W (W is their intersection)."""
    g_top = -pts[..., 1]  # positive below the +x axis
    g_bot = math.sin(wedge_angle) * pts[..., 0] + math.cos(wedge_angle) * pts[..., 1]
    return g_top, g_bot


def in_obstacle(pts: np.ndarray, wedge_angle: float) -> np.ndarray:
    """True where a point lies strictly inside the wedge (by more than a relative tolerance)."""
    pts = np.asarray(pts, dtype=float)
    g1, g2 = _edge_margins(pts, wedge_angle)
    scale = _TOL * np.maximum(1.0, np.linalg.norm(pts, axis=-1))
    return (g1 > scale) & (g2 > scale)


def free_polar_angle(pts: np.ndarray, wedge_angle: float) -> np.ndarray:
    """Polar angle in [0, 2 pi - theta_o] of free points (rounding-level intrusions in W snap to an edge)."""
    pts = np.asarray(pts, dtype=float)
    a = np.mod(np.arctan2(pts[..., 1], pts[..., 0]), 2.0 * math.pi)
    top = 2.0 * math.pi - wedge_angle
    return np.where(a > top, np.where(a > 2.0 * math.pi - 0.5 * wedge_angle, 0.0, top), a)


def segment_blocked(p: np.ndarray, q: np.ndarray, wedge_angle: float) -> np.ndarray:
    """True where the segment p-q meets the open wedge (broadcasts over leading axes).

    On a segment x(s) = p + s (q - p) both edge margins are affine in s; the segment meets W iff the largest
    value over s in [0, 1] of the smaller margin is positive. That maximum of a concave piecewise-affine
    function is reached at s = 0, s = 1 or where the two margins are equal.
    """
    p = np.asarray(p, dtype=float)
    q = np.asarray(q, dtype=float)
    a1, a2 = _edge_margins(p, wedge_angle)
    b1, b2 = _edge_margins(q, wedge_angle)
    best = np.maximum(np.minimum(a1, a2), np.minimum(b1, b2))
    denom = (b1 - a1) - (b2 - a2)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(denom != 0.0, (a2 - a1) / denom, -1.0)
    inside = (s > 0.0) & (s < 1.0)
    mid = np.where(inside, a1 + s * (b1 - a1), -np.inf)
    best = np.maximum(best, mid)
    scale = _TOL * np.maximum(1.0, np.maximum(np.linalg.norm(p, axis=-1), np.linalg.norm(q, axis=-1)))
    return best > scale


def reachable_samples(e0: np.ndarray, radius: float, wedge_angle: float, n: int = 720) -> np.ndarray:
    """Points sampling the boundary of the evader's reachable set of the given radius (module docstring).

    The samples are: ``n`` points of the circle |q - e0| = radius, points along both edges inside the disc,
    and, once radius >= |e0|, ``n // 4`` points around O at distance radius - |e0| on each free angle; the
    points that are not reachable (inside W, or behind W as seen from e0) are dropped. ``e0`` itself is
    always included.
    """
    e0 = np.asarray(e0, dtype=float)
    if radius <= 0.0:
        return e0[None, :]
    phi = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    ring = e0 + radius * np.stack([np.cos(phi), np.sin(phi)], axis=1)
    re = float(np.hypot(*e0))
    edges = []
    for ang in (0.0, -wedge_angle):
        u = np.array([math.cos(ang), math.sin(ang)])
        proj = float(e0 @ u)
        disc = radius**2 - (re**2 - proj**2)  # chord of the disc on the line through O along u
        if disc >= 0.0:
            lo, hi = max(proj - math.sqrt(disc), 0.0), max(proj + math.sqrt(disc), 0.0)
            s = np.linspace(lo, hi, 65) * (1.0 - 1e-12)  # stay inside the disc
            edges.append(s[:, None] * u)
    pts = np.concatenate([ring, *edges, e0[None, :]])
    keep = ~in_obstacle(pts, wedge_angle) & ~segment_blocked(e0, pts, wedge_angle)
    pts = pts[keep]
    if radius >= re:
        rho = max(radius - re, 1e-9 * max(re, 1.0))
        ang = np.linspace(0.0, 2.0 * math.pi - wedge_angle, max(n // 4, 8))
        pts = np.concatenate([pts, rho * np.stack([np.cos(ang), np.sin(ang)], axis=1)])
    return pts


def sees_reachable_set(
    p: np.ndarray, e0: np.ndarray, t: float, *, wedge_angle: float, v_e: float, n: int = 720
) -> bool:
    """Whether a pursuer at p sees every sampled point of the evader's reachable set at time t.

    Besides the generic samples, the two disc points farthest from the line through p and O are tested
    (the shadow of W seen from p is bounded by that line, so they are the first disc points to enter it).
    """
    p = np.asarray(p, dtype=float)
    e0 = np.asarray(e0, dtype=float)
    r = v_e * t
    pts = reachable_samples(e0, r, wedge_angle, n)
    norm = float(np.hypot(*p))
    if r > 0.0 and norm > 0.0:
        nrm = np.array([-p[1], p[0]]) / norm
        extra = e0 + r * np.stack([nrm, -nrm]) * (1.0 - 1e-12)
        ok = ~in_obstacle(extra, wedge_angle) & ~segment_blocked(e0, extra, wedge_angle)
        pts = np.concatenate([pts, extra[ok]])
    return not bool(segment_blocked(p, pts, wedge_angle).any())


@dataclass(frozen=True)
class PathCheck:
    """Result of :func:`path_survival_time`.

    Attributes:
        survival_time: first time the pursuer fails to see the evader's reachable set (bisected to
            ``1e-9`` relative); ``math.inf`` if it never fails and ends in the star region; the last sample
            time if it never fails but ends elsewhere (then ``horizon_reached`` is True).
        horizon_reached: the path ended without a failure and outside the star region.
        max_speed: the largest speed over the path's segments.
        speed_ok: ``max_speed <= v_p (1 + speed_tol)`` (True when no ``v_p`` was given).
        obstacle_time: first sample time whose point or outgoing segment meets the obstacle; None if never.
    """

    survival_time: float
    horizon_reached: bool
    max_speed: float
    speed_ok: bool
    obstacle_time: float | None


def path_survival_time(
    path_times: np.ndarray,
    path_points: np.ndarray,
    e0: np.ndarray,
    *,
    wedge_angle: float,
    v_e: float,
    v_p: float | None = None,
    speed_tol: float = 1e-6,
    substeps: int = 2,
    n: int = 720,
) -> PathCheck:
    """Check a sampled pursuer trajectory (linear between samples) directly against the game's rules.

    Args:
        path_times: (K,) increasing times starting at 0 (the evader leaves e0 at time 0).
        path_points: (K, 2) pursuer positions in the corner frame.
        e0: the evader's initial position.
        wedge_angle: theta_o in (0, pi).
        v_e: the evader's maximum speed (> 0).
        v_p: the pursuer's maximum speed, to check the path's speed against (optional).
        speed_tol: relative slack of the speed check.
        substeps: extra visibility checks inside each segment (failures shorter than a segment's
            1 / (substeps + 1) may be missed).
        n: number of circle samples of the reachable set.

    Returns:
        A :class:`PathCheck`.

    Raises:
        ValueError: naming the culprit for malformed arrays, non-increasing times, a first time other than
            0, non-finite values, non-positive speeds or a bad wedge angle.
    """
    wedge_angle = check_wedge_angle(wedge_angle)
    times = np.asarray(path_times, dtype=float)
    pts = np.asarray(path_points, dtype=float)
    e0 = np.asarray(e0, dtype=float)
    if times.ndim != 1 or times.size < 1 or not np.isfinite(times).all():
        raise ValueError("path_times must be a non-empty finite 1-D array")
    if pts.shape != (times.size, 2) or not np.isfinite(pts).all():
        raise ValueError(f"path_points must be a finite ({times.size}, 2) array, got shape {pts.shape}")
    if times[0] != 0.0 or (np.diff(times) <= 0.0).any():
        raise ValueError("path_times must start at 0 and increase strictly")
    if e0.shape != (2,) or not np.isfinite(e0).all() or in_obstacle(e0, wedge_angle):
        raise ValueError(f"e0 must be a finite free point (x, y), got {e0!r}")
    if not (math.isfinite(v_e) and v_e > 0.0):
        raise ValueError(f"v_e must be positive, got {v_e!r}")
    if v_p is not None and not (math.isfinite(v_p) and v_p > 0.0):
        raise ValueError(f"v_p must be positive, got {v_p!r}")
    steps = np.diff(pts, axis=0)
    speeds = np.linalg.norm(steps, axis=1) / np.diff(times) if times.size > 1 else np.zeros(0)
    max_speed = float(speeds.max()) if speeds.size else 0.0
    speed_ok = v_p is None or max_speed <= v_p * (1.0 + speed_tol)
    hit = in_obstacle(pts, wedge_angle)
    if times.size > 1:
        hit[:-1] |= segment_blocked(pts[:-1], pts[1:], wedge_angle)
    obstacle_time = float(times[np.argmax(hit)]) if hit.any() else None

    def position(t: float) -> np.ndarray:
        return np.array([np.interp(t, times, pts[:, 0]), np.interp(t, times, pts[:, 1])])

    def ok(t: float) -> bool:
        return sees_reachable_set(position(t), e0, t, wedge_angle=wedge_angle, v_e=v_e, n=n)

    fine = np.concatenate(
        [np.linspace(a, b, substeps + 2)[:-1] for a, b in itertools.pairwise(times)] + [times[-1:]]
    )
    prev = None
    for t in fine:
        if not ok(float(t)):
            if prev is None:
                return PathCheck(0.0, False, max_speed, speed_ok, obstacle_time)
            lo, hi = prev, float(t)
            while hi - lo > 1e-9 * max(hi, 1e-12):
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if ok(mid) else (lo, mid)
            return PathCheck(lo, False, max_speed, speed_ok, obstacle_time)
        prev = float(t)
    end = pts[-1]
    psi = float(free_polar_angle(end, wedge_angle))
    in_star = float(np.hypot(*end)) == 0.0 or math.pi - wedge_angle - 1e-12 <= psi <= math.pi + 1e-12
    if in_star:
        return PathCheck(math.inf, False, max_speed, speed_ok, obstacle_time)
    return PathCheck(float(times[-1]), True, max_speed, speed_ok, obstacle_time)
