"""The analytic corner pursuer: the paper's §III solution as a receding-horizon policy.

On a corner-game map (one convex wedge whose edges run to the bounds, recognised from its
geometry: `vistrack.policies.starts.corner_game`; the built-in `corner` map, or any map that
is it moved and turned) the pursuer re-solves the corner game from the current positions at
every step and moves, for one control period dt, exactly along the optimal trajectory of that solution: the command is
the chord from its position to ``solution.position(dt)`` divided by v_p dt (at most full
speed, since the optimal trajectory runs at full speed). Why this keeps the guarantee: the
remainder of the step-k plan is feasible from step k + 1 against the evader's new, smaller
reachable disc (it lies inside the old one), so T*(p_k, e_k) >= T*(p_0, e_0) - k dt, and the
line of sight holds at every step time before T*(p_0, e_0) up to one step of sampling.

* Inside S* ("star") it holds still: S* sees all free space and holding never leaves it.
* The race to S* ("to_star") follows the solver's straight run, which stops on S*: no
  overshoot out of S* on the far side, whatever dt.
* Where the solver cannot answer ("hidden": LOS is already lost; a player numerically on the
  obstacle's boundary; or the solver raising RuntimeError, counted in `solver_errors`) it
  keeps its current plan if it has one, else moves towards the nearest point of S*.
* Plans the arena cannot carry out (`plan_realisable`, decided on the whole trajectory, not
  on samples: through a wall of the bounds, or closer than the agent radius to the obstacle,
  e.g. through O) are not adopted while the
  current plan is still realisable; the current plan stays feasible in the game, so the
  guarantee of the start is kept whenever the start's own plan was realisable.

On any other map (whatever its params say) there is no guarantee to keep, and it follows the local
corner game of one corner: the convex vertex visible to both players with the least
d_p + d_e, i.e. exactly the distance-weighted pursuit field without the evader term
(`FieldPursuer(weighting="distance", evader_weight=0)`, tabulated game, straight at the
evader when no vertex is shared).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numpy as np

from vistrack.envs.state import TrackingMap, WorldState
from vistrack.policies.corner import Corner, CornerSolution, solve
from vistrack.policies.corner_arena import plan_realisable
from vistrack.policies.fields import FieldPursuer
from vistrack.policies.starts import corner_game


def exact_corner(tracking_map: TrackingMap) -> Corner | None:
    """The solver's `Corner` (its frame) if the map is the corner game, from its geometry, else None.

    The map's params never make it one (a file may carry any ``wedge_angle``); on the built-in
    `corner` map the corner is exactly the solver's frame (vertex at O, edges at 0 and -theta_o).
    """
    return corner_game(tracking_map)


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


def _chord(sol: CornerSolution, p_local: np.ndarray, t: float, v_p: float, dt: float) -> np.ndarray:
    """Local command that moves from p_local to the plan's position at time t in one step."""
    chord = (np.asarray(sol.position(t)) - p_local) / (v_p * dt)
    n = float(np.hypot(*chord))
    return chord / n if n > 1.0 else chord  # > 1 by roundoff only: the plan runs at full speed



@dataclass
class _Plan:
    solution: CornerSolution
    t0: float  # episode time at which it was solved
    realisable: bool


@dataclass
class CornerPursuer:
    """Receding-horizon optimal corner pursuer (see the module docstring).

    Attributes:
        agent: the pursuer it drives.
        commit: once a solve gives T* = inf, follow that winning plan to its end instead of
            re-solving (its remainder stays feasible against the shrinking reachable discs,
            so it keeps winning; this only saves solver calls). A step that leaves the plan
            (e.g. pushed off by an obstacle) drops it and re-solves.
        solver_errors: solves that raised RuntimeError (the solver found no strategy: a solver
            bug); the pursuer then keeps its current plan or heads for S*.
    """

    agent: str
    commit: bool = True
    solver_errors: int = field(default=0, init=False)
    _elsewhere: FieldPursuer | None = field(default=None, init=False, repr=False)
    _plan: _Plan | None = field(default=None, init=False, repr=False)

    def reset(self, seed: int | None = None) -> None:
        self._plan = None

    def act(self, obs: np.ndarray, state: WorldState) -> np.ndarray:
        p = np.asarray(state.positions[self.agent], dtype=np.float64)
        evader = min(state.evaders, key=lambda a: float(np.hypot(*(state.positions[a] - p))))
        e = np.asarray(state.positions[evader], dtype=np.float64)
        v_p, v_e = float(state.max_speeds[self.agent]), float(state.max_speeds[evader])
        corner = exact_corner(state.map)
        if corner is None:
            if self._elsewhere is None:
                self._elsewhere = FieldPursuer(self.agent, weighting="distance", evader_weight=0.0)
            return self._elsewhere.act(obs, state)
        cmd = self._step(corner, state, p, e, v_p, v_e)
        return np.clip(cmd, -1.0, 1.0).astype(np.float32)

    def _step(self, corner: Corner, state: WorldState, p: np.ndarray, e: np.ndarray, v_p: float,
              v_e: float) -> np.ndarray:
        theta, dt, now = corner.wedge_angle, float(state.dt), float(state.time)
        p_loc, e_loc = corner.to_local(p), corner.to_local(e)
        plan = self._plan
        if plan is not None:
            elapsed = now - plan.t0
            drift = np.hypot(*(np.asarray(plan.solution.position(elapsed)) - p_loc))
            finished = elapsed >= plan.solution.end_time() and math.isfinite(plan.solution.time)
            if drift > 1e-6 * max(1.0, float(np.hypot(*p_loc))) or finished:
                plan = self._plan = None
            elif self.commit and math.isinf(plan.solution.time):
                return self._follow(corner, plan, p_loc, now, v_p, dt)
        try:
            sol = solve_memo(p_loc, e_loc, wedge_angle=theta, v_p=v_p, v_e=v_e)
        except ValueError:  # a player on the obstacle boundary up to roundoff
            return corner.vec_to_world(star_heading(p_loc, theta))
        except RuntimeError as exc:  # the solver found no strategy: its bug, counted and warned
            self.solver_errors += 1
            warnings.warn(f"corner pursuer: {exc}; heading for S* instead", RuntimeWarning, stacklevel=2)
            if plan is not None:
                return self._follow(corner, plan, p_loc, now, v_p, dt)
            return corner.vec_to_world(star_heading(p_loc, theta))
        if sol.strategy == "star":
            self._plan = None
            return np.zeros(2)
        if sol.strategy == "hidden":
            self._plan = None
            return corner.vec_to_world(star_heading(p_loc, theta))
        ok = plan_realisable(sol, corner, state.map, float(state.radius))
        if ok or plan is None or not plan.realisable:
            plan = self._plan = _Plan(sol, now, ok)
        return self._follow(corner, plan, p_loc, now, v_p, dt)

    @staticmethod
    def _follow(corner: Corner, plan: _Plan, p_loc: np.ndarray, now: float, v_p: float,
                dt: float) -> np.ndarray:
        elapsed = now - plan.t0
        if elapsed >= plan.solution.end_time():
            return np.zeros(2)  # a winning plan's end: in S* (or at O); hold
        return corner.vec_to_world(_chord(plan.solution, p_loc, elapsed + dt, v_p, dt))
