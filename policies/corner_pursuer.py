"""The analytic corner pursuer: the paper's §III solution as a receding-horizon policy.

On the `corner` map (its `params["wedge_angle"]` set; world frame = solver frame) the pursuer
re-solves the corner game from the current positions at every step and moves, for one
control period dt, exactly along the optimal trajectory of that solution: the command is
the chord from its position to ``solution.position(dt)`` divided by v_p dt (at most full
speed, since the optimal trajectory runs at full speed). Why this keeps the guarantee: the
remainder of the step-k plan is feasible from step k + 1 against the evader's new, smaller
reachable disc (it lies inside the old one), so T*(p_k, e_k) >= T*(p_0, e_0) - k dt, and the
line of sight holds at every step time before T*(p_0, e_0) up to one step of sampling.

* Inside S* ("star") it holds still: S* sees all free space and holding never leaves it.
* The race to S* ("to_star") follows the solver's straight run, which stops on S*: no
  overshoot out of S* on the far side, whatever dt.
* Where the solver cannot answer ("hidden": LOS is already lost; or a player numerically on
  the obstacle's boundary) it moves towards the nearest point of S*.

On any other map (no wedge_angle) it plays the same receding-horizon rule around one local
corner: the convex vertex visible to both players with the least d_p + d_e (the distance
weighting of the pursuit fields, `vistrack.policies.fields`, without the evader term); with
no such vertex it moves straight at the evader.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vistrack.envs.state import TrackingMap, WorldState
from vistrack.policies.base import heading_to_action
from vistrack.policies.corner import Corner, CornerSolution, solve
from vistrack.policies.geometry import MapCorners, vertices_visible


def exact_corner(tracking_map: TrackingMap) -> Corner | None:
    """The solver-frame corner of a `corner` map (vertex at O, edges at 0 and -theta_o), else None."""
    theta = tracking_map.params.get("wedge_angle")
    if theta is None:
        return None
    theta = float(theta)
    return Corner(np.zeros(2), np.array([1.0, 0.0]), np.array([math.cos(theta), -math.sin(theta)]))


def dominant_corner(mc: MapCorners, p: np.ndarray, e: np.ndarray) -> int | None:
    """Index of the convex vertex seen by both p and e with the least |p - v| + |e - v|, or None."""
    both = vertices_visible(p[None], mc)[0] & vertices_visible(e[None], mc)[0]
    if not both.any():
        return None
    d = np.hypot(*(mc.vertices - p).T) + np.hypot(*(mc.vertices - e).T)
    return int(np.argmin(np.where(both, d, np.inf)))


def star_heading(p_local: np.ndarray, wedge_angle: float) -> np.ndarray:
    """Local unit heading towards the nearest point of S* (zero inside S* or at O)."""
    psi = math.atan2(p_local[1], p_local[0]) % (2 * math.pi)
    lo, hi = math.pi - wedge_angle, math.pi
    r = float(np.hypot(*p_local))
    if lo <= psi <= hi or r == 0.0:
        return np.zeros(2)
    # the boundary ray of S* nearer in angle; beyond a right angle the nearest point is O
    ray = lo if abs(psi - lo) <= abs(psi - hi) else hi
    diff = math.remainder(psi - ray, 2 * math.pi)
    if abs(diff) >= math.pi / 2:
        target = np.zeros(2)
    else:
        target = r * math.cos(diff) * np.array([math.cos(ray), math.sin(ray)])
    d = target - p_local
    n = float(np.hypot(*d))
    return d / n if n > 0 else np.zeros(2)


_MEMO: dict[tuple[float, ...], CornerSolution] = {}
_MEMO_SIZE = 64


def solve_memo(p_local: np.ndarray, e_local: np.ndarray, *, wedge_angle: float, v_p: float,
               v_e: float) -> CornerSolution:
    """`solve` with a small memo of the latest answers.

    The corner pursuer and the tangent evader solve the very same game from the same step's
    snapshot; the memo (keyed on the exact floats) makes that one solve per step.
    """
    key = (float(p_local[0]), float(p_local[1]), float(e_local[0]), float(e_local[1]),
           float(wedge_angle), float(v_p), float(v_e))
    sol = _MEMO.get(key)
    if sol is None:
        sol = solve(p_local, e_local, wedge_angle=wedge_angle, v_p=v_p, v_e=v_e)
        if len(_MEMO) >= _MEMO_SIZE:
            _MEMO.pop(next(iter(_MEMO)))
        _MEMO[key] = sol
    return sol


def receding_step(corner: Corner, p: np.ndarray, e: np.ndarray, *, v_p: float, v_e: float,
                  dt: float) -> np.ndarray:
    """World velocity command (fraction of v_p, norm <= 1) for one step of the corner plan."""
    theta = corner.wedge_angle
    p_loc, e_loc = corner.to_local(p), corner.to_local(e)
    try:
        sol = solve_memo(p_loc, e_loc, wedge_angle=theta, v_p=v_p, v_e=v_e)
    except ValueError:  # a player on the obstacle boundary up to roundoff
        return corner.vec_to_world(star_heading(p_loc, theta))
    if sol.strategy == "star":
        return np.zeros(2)
    if sol.strategy == "hidden":
        return corner.vec_to_world(star_heading(p_loc, theta))
    chord = (np.asarray(sol.position(dt)) - p_loc) / (v_p * dt)
    n = float(np.hypot(*chord))
    if n > 1.0:  # roundoff only: the optimal trajectory runs at full speed
        chord = chord / n
    return corner.vec_to_world(chord)


@dataclass
class CornerPursuer:
    """Receding-horizon optimal corner pursuer (see the module docstring)."""

    agent: str

    def reset(self, seed: int | None = None) -> None:
        return None

    def act(self, obs: np.ndarray, state: WorldState) -> np.ndarray:
        p = np.asarray(state.positions[self.agent], dtype=np.float64)
        evader = min(state.evaders, key=lambda a: float(np.hypot(*(state.positions[a] - p))))
        e = np.asarray(state.positions[evader], dtype=np.float64)
        v_p, v_e = float(state.max_speeds[self.agent]), float(state.max_speeds[evader])
        corner = exact_corner(state.map)
        if corner is None:
            mc = MapCorners.of(state.map)
            k = dominant_corner(mc, p, e)
            if k is None:
                return heading_to_action(e - p)
            corner = mc.corners[k]
        cmd = receding_step(corner, p, e, v_p=v_p, v_e=v_e, dt=float(state.dt))
        return np.clip(cmd, -1.0, 1.0).astype(np.float32)
