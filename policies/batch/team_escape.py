"""The scripted evaders' move at one chosen corner, vectorised over worlds (team-split's last step).

Frame and units as in `vistrack.envs.batch.snapshot` (world coordinates, m); "local" means a
corner's solver frame (`vistrack.policies.corner`: vertex at O, obstacle between polar angles
-theta_o and 0). `escape_moves` is, row by row, `evaders.escape_action` with a single corner:
the tangent point of the evader's reachable disc (`evaders.tangent_point`, `escape_side`) where
the escape is a class-1/2 one, else round the corner into the pursuer's shadow
(`evaders.around_heading`). Every float operation is the scalar functions' own, so the actions
are equal to theirs bit for bit (tested: `tests/policies/test_team_escape.py`):

* the frame changes are stacked ``matmul`` with each `Corner`'s own rotation, in its layout (the
  transpose a view, as ``rot.T``), as its ``to_local`` / ``vec_to_world`` compute them (an
  elementwise or einsum product, or a contiguous copy of the transpose, rounds differently: the
  matrix product goes to BLAS, whose kernel depends on the layout and may fuse multiply-adds);
* the angles use numpy's ``arctan2`` / ``hypot`` where the scalar code does (a ufunc gives the same
  answer for an element of an array as for a scalar), and Python's ``math.asin`` / ``cos`` /
  ``sin`` element by element where the scalar code calls `math` (numpy's vectorised forms may
  differ from the C library in the last bit);
* branches are masks; Python's ``min`` / ``max`` of two floats are ``np.minimum`` /
  ``np.maximum`` (no NaN reaches them).
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Callable

import numpy as np

from vistrack.policies.batch.base import headings_to_actions
from vistrack.policies.map_corners import MapCorners, polar

TWO_PI = 2 * math.pi
_FRAMES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _frames(mc: MapCorners) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Each corner's (vertex (M, 2), rotation world -> local (M, 2, 2), its transpose, wedge (M,)),
    taken from the `Corner` objects themselves."""
    if mc not in _FRAMES:
        rot = np.array([c._rot for c in mc.corners], dtype=np.float64).reshape(-1, 2, 2)
        _FRAMES[mc] = (np.array([c.vertex for c in mc.corners], dtype=np.float64).reshape(-1, 2), rot,
                       rot.transpose(0, 2, 1),   # a view, as the scalar `rot.T`: BLAS rounds by layout
                       np.array([c.wedge_angle for c in mc.corners], dtype=np.float64))
    return _FRAMES[mc]


def _math(f: Callable[[float], float], x: np.ndarray) -> np.ndarray:
    """`f` (a `math` function) element by element, as the scalar code computes it."""
    return np.fromiter((f(v) for v in x.tolist()), dtype=np.float64, count=len(x))


def _u(angle: np.ndarray) -> np.ndarray:
    """(W, 2) unit vectors (`evaders._u` row by row)."""
    return np.stack([_math(math.cos, angle), _math(math.sin, angle)], axis=1)


def _free_angle(psi: np.ndarray, theta: np.ndarray) -> np.ndarray:
    return np.where(psi > TWO_PI - theta, psi - TWO_PI, psi)


def to_local(mc: MapCorners, points: np.ndarray, corner: np.ndarray) -> np.ndarray:
    """(W, 2) world points in the frames of corners `corner` (W,): `Corner.to_local` row by row."""
    vert, _, rot_t, _ = _frames(mc)
    return (np.asarray(points, dtype=np.float64) - vert[corner])[:, None, :] @ rot_t[corner]


def vec_to_world(mc: MapCorners, vectors: np.ndarray, corner: np.ndarray) -> np.ndarray:
    """(W, 2) local vectors of corners `corner` (W,) in the world frame: `Corner.vec_to_world`."""
    _, rot, _, _ = _frames(mc)
    return (np.asarray(vectors, dtype=np.float64)[:, None, :] @ rot[corner])[:, 0]


def around_headings(mc: MapCorners, corner: np.ndarray, p: np.ndarray, e: np.ndarray,
                    clearance: float) -> np.ndarray:
    """(W, 2) world unit headings round corners `corner` (W,) into the shadow of pursuers `p`
    (W, 2) for evaders `e` (W, 2): `evaders.around_heading` row by row."""
    theta = _frames(mc)[3][corner]
    top = TWO_PI - theta
    p_loc, e_loc = to_local(mc, p, corner)[:, 0], to_local(mc, e, corner)[:, 0]
    psi_p = _free_angle(polar(p_loc), theta)
    psi_e = np.minimum(np.maximum(_free_angle(polar(e_loc), theta), 0.0), top)
    margin = np.minimum(math.pi / 6, 0.25 * top)
    upper = psi_p <= math.pi - theta / 2
    start_u = np.maximum(psi_p, 0.0) + math.pi
    start_l = np.minimum(psi_p, top) - math.pi
    target = np.where(upper, np.minimum(np.maximum((start_u + top) / 2, start_u), top - margin),
                      np.maximum(np.minimum(start_l / 2, start_l), margin))
    step = target - psi_e
    far = np.abs(step) > math.pi / 2
    goal = clearance * _u(np.where(far, psi_e + np.copysign(math.pi / 2, step), target))
    d = goal - e_loc
    n = np.hypot(d[:, 0], d[:, 1])
    with np.errstate(invalid="ignore", divide="ignore"):
        unit = np.where((n > 0)[:, None], d / n[:, None], _u(target))
    return vec_to_world(mc, unit, corner)


def escape_moves(mc: MapCorners, corner: np.ndarray, time: np.ndarray, tangent: np.ndarray, p: np.ndarray,
                 e: np.ndarray, v_e: float, clearance: float) -> np.ndarray:
    """(W, 2) float32 actions: row w is ``evaders.escape_action([mc.corners[corner[w]]],
    [time[w]], [tangent[w]], p[w], e[w], v_e, clearance)`` (see the module docstring)."""
    corner = np.asarray(corner, dtype=np.int64)
    tangent = np.asarray(tangent, dtype=bool)
    heading = np.zeros((len(corner), 2))
    if (~tangent).any():
        r = np.flatnonzero(~tangent)
        heading[r] = around_headings(mc, corner[r], p[r], e[r], clearance)
    if tangent.any():
        r = np.flatnonzero(tangent)
        heading[r] = _tangent_headings(mc, corner[r], np.asarray(time, dtype=np.float64)[r], p[r], e[r], v_e)
    return headings_to_actions(heading)


def _tangent_headings(mc: MapCorners, corner: np.ndarray, time: np.ndarray, p: np.ndarray, e: np.ndarray,
                      v_e: float) -> np.ndarray:
    """World headings to the tangent points (`evaders.escape_action`'s tangent branch, one corner)."""
    theta = _frames(mc)[3][corner]
    e_loc, p_loc = to_local(mc, e, corner)[:, 0], to_local(mc, p, corner)[:, 0]
    r_e = np.hypot(e_loc[:, 0], e_loc[:, 1])
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.minimum(1.0, v_e * time / r_e)
    alpha = np.where(r_e > 0, _math(math.asin, np.where(r_e > 0, ratio, 0.0)), math.pi / 2)
    side = np.where(_free_angle(polar(p_loc), theta) < math.pi - theta / 2, 1.0, -1.0)
    goal = (r_e * _math(math.cos, alpha))[:, None] * _u(polar(e_loc) + side * alpha)
    d = goal - e_loc
    on_line = np.hypot(d[:, 0], d[:, 1]) <= 1e-9 * np.maximum(1.0, r_e)
    d = np.where(on_line[:, None], side[:, None] * np.stack([-e_loc[:, 1], e_loc[:, 0]], axis=1), d)
    return vec_to_world(mc, d, corner)
