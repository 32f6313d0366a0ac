"""The white-box adversary evader ("adversary"): a one-step best response to the corner pursuer.

A probe for the corner pursuer's guarantee, stronger than `tangent` (which runs to the tangent
point of the start's optimal play, the best response to the *optimal* pursuer in class 1 but not
in class 2, where the pursuer's path bends). World frame = solver frame on the `corner` map
(see `vistrack.policies.corner`). Every step it:

1. predicts the pursuer's next position. The corner pursuer is deterministic: the adversary
   runs its own copy of it (`CornerPursuer`, same class, same settings) on the very snapshot the
   real pursuer acts on, so the copy holds the same plan and returns the same command;
   p' = p + v_p dt * command (the env clips commands to the unit disc);
2. lists candidate headings: `n_headings` unit vectors evenly spaced in angle, plus the headings
   `tangent` and `to-corner` would take from this snapshot; each moves the evader to
   e' = e + v_e dt * heading. Candidates the env would stop (e' closer than the agent radius to
   the obstacle, or outside the walls) are dropped;
3. solves T*(p', e') for all candidates in one `solve_grid` call and takes the smallest:
   T* = 0 means the predicted next state is already out of sight. Among candidates within
   `TIE_RTOL` of the smallest T* it takes the one nearest to hiding: the least turn
   psi_p + pi - psi_e that l_t still needs before it passes the pursuer (canonical frame).
   Remaining ties go to `tangent`, then `to-corner`, then the ring in order. When the pursuer
   will be in S* (T* = inf whatever the evader does) it plays `tangent` without solving.

At the vertex (within `AT_VERTEX` agent radii of O plus one step) it plays `to-corner`, which
slips round the vertex into the pursuer's shadow: the game's evader reaches O itself (then
T* = R_e / v_e is spent), the env's disc evader stops one radius short and must go round at
that distance, which every candidate's T* (growing with R_e) would refuse.

Against the optimal pursuer T*(next) >= T*(now) - dt whatever the evader does (the remainder of
the pursuer's plan stays feasible); `min_drop` records the largest T*(now) - dt - T*(next) seen
in an episode (> 0 beyond roundoff would be a bug in the solver or the pursuer).
Off the corner map (no exact corner) it plays `tangent`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from vistrack.envs.state import WorldState
from vistrack.policies.base import heading_to_action
from vistrack.policies.corner import geometry as geo
from vistrack.policies.corner import solve_grid
from vistrack.policies.corner_pursuer import CornerPursuer, exact_corner, solve_memo
from vistrack.policies.evaders import TangentEvader, ToCornerEvader
from vistrack.policies.map_corners import MapCorners, edge_clearance, inside_obstacle

TIE_RTOL = 1e-6
"""Candidates whose T* is within this relative margin of the smallest count as ties."""
AT_VERTEX = 2.0
"""Agent radii (plus one step) from O within which the adversary goes round the vertex."""


@dataclass
class AdversaryEvader:
    """One-step best response to a predicted corner pursuer (see the module docstring).

    Attributes:
        agent: the evader it drives.
        n_headings: evenly spaced candidate headings (besides tangent's and to-corner's).
        predictions: (step time, predicted pursuer position) of the episode's steps, for checks.
        min_drop: largest T*(now) - dt - T*(next) of the chosen moves in this episode (inf - inf
            and finite - inf count as -inf).
    """

    agent: str
    n_headings: int = 32
    predictions: list[tuple[float, np.ndarray]] = field(default_factory=list, init=False, repr=False)
    min_drop: float = field(default=-math.inf, init=False)
    _shadow: dict[str, CornerPursuer] = field(default_factory=dict, init=False, repr=False)
    _tangent: TangentEvader = field(init=False, repr=False)
    _to_corner: ToCornerEvader = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if int(self.n_headings) < 4:
            raise ValueError(f"n_headings must be >= 4, got {self.n_headings!r}")
        self._tangent = TangentEvader(self.agent)
        self._to_corner = ToCornerEvader(self.agent)
        ang = np.linspace(0.0, 2 * math.pi, int(self.n_headings), endpoint=False)
        self._ring = np.stack([np.cos(ang), np.sin(ang)], axis=1)

    def reset(self, seed: int | None = None) -> None:
        self._shadow = {}
        self.predictions = []
        self.min_drop = -math.inf

    def act(self, obs: np.ndarray, state: WorldState) -> np.ndarray:
        tangent = np.asarray(self._tangent.act(obs, state), dtype=np.float64)
        corner = exact_corner(state.map)
        if corner is None:
            return tangent.astype(np.float32)
        e = np.asarray(state.positions[self.agent], dtype=np.float64)
        pursuer = min(state.pursuers, key=lambda a: float(np.hypot(*(state.positions[a] - e))))
        p = np.asarray(state.positions[pursuer], dtype=np.float64)
        v_p, v_e, dt = float(state.max_speeds[pursuer]), float(state.max_speeds[self.agent]), float(state.dt)
        # the corner pursuer reads only the snapshot (its observation argument is unused)
        command = _clipped(self._shadow_of(pursuer).act(np.zeros(0, dtype=np.float32), state))
        p_next = p + v_p * dt * command
        self.predictions.append((float(state.time), p_next))
        to_corner = self._to_corner.act(obs, state)
        if float(np.hypot(*corner.to_local(e))) <= AT_VERTEX * float(state.radius) + v_e * dt:
            return np.asarray(to_corner, dtype=np.float32)
        theta = corner.wedge_angle
        if geo.in_star(*geo.polar(corner.to_local(p_next), theta), theta):  # T* = inf for every move
            return tangent.astype(np.float32)
        heads = np.vstack([_clipped(tangent), _clipped(to_corner), self._ring])
        e_next = e + v_e * dt * heads
        ok = _free(e_next, state)
        if not ok.any():
            return tangent.astype(np.float32)
        cand = np.nonzero(ok)[0]
        sol = solve_grid(corner.to_local(p_next), corner.to_local(e_next[cand]), wedge_angle=theta, v_p=v_p,
                         v_e=v_e)
        times = np.where(np.isnan(sol.time), np.inf, sol.time)  # "obstacle" cells: not a choice
        best = float(times.min())
        tied = times <= best + TIE_RTOL * max(best, 1.0) if math.isfinite(best) else np.isinf(times)
        turn = hiding_turn(corner.to_local(p_next), corner.to_local(e_next[cand]), theta)
        k = int(np.argmin(np.where(tied, turn, np.inf)))
        self._record_drop(p, e, theta, v_p, v_e, dt, float(times[k]))
        return heading_to_action(heads[cand[k]])

    def _shadow_of(self, pursuer: str) -> CornerPursuer:
        shadow = self._shadow.get(pursuer)
        if shadow is None:
            shadow = self._shadow[pursuer] = CornerPursuer(pursuer)
            shadow.reset()
        return shadow

    def _record_drop(self, p: np.ndarray, e: np.ndarray, theta: float, v_p: float, v_e: float, dt: float,
                     t_next: float) -> None:
        try:
            now = solve_memo(p, e, wedge_angle=theta, v_p=v_p, v_e=v_e).time
        except (ValueError, RuntimeError):
            return
        if math.isfinite(now) and math.isfinite(t_next):
            self.min_drop = max(self.min_drop, now - dt - t_next)


def hiding_turn(p_loc: np.ndarray, e_loc: np.ndarray, wedge_angle: float) -> np.ndarray:
    """How far (rad) l_t must still turn before it passes the pursuer at p_loc (solver frame), for
    each evader position e_loc (K, 2): psi_p + pi - psi_e with the pursuer mirrored into U;
    < 0: already hidden; inf where the pursuer is in S* (nothing to hide from)."""
    r_p, psi_p = geo.polar(p_loc, wedge_angle)
    if geo.in_star(r_p, psi_p, wedge_angle):
        return np.full(len(e_loc), np.inf)
    e = e_loc @ geo.mirror_matrix(wedge_angle).T if psi_p > math.pi else e_loc
    p = geo.mirror_matrix(wedge_angle) @ p_loc if psi_p > math.pi else p_loc
    return geo.polar(p, wedge_angle)[1] + math.pi - geo.polar(e, wedge_angle)[1]


def _clipped(action: np.ndarray) -> np.ndarray:
    """The velocity fraction the env applies for an action (clipped to the unit disc)."""
    a = np.asarray(action, dtype=np.float64)
    n = float(np.hypot(*a))
    return a / n if n > 1.0 else a


def _free(points: np.ndarray, state: WorldState) -> np.ndarray:
    """Which evader positions the env would accept (in the walls, off the obstacle by the radius)."""
    r = float(state.radius)
    ok = np.ones(len(points), dtype=bool)
    if state.map.bounds is not None:
        x0, y0, x1, y1 = state.map.bounds
        ok &= ((points[:, 0] >= x0 + r) & (points[:, 0] <= x1 - r) & (points[:, 1] >= y0 + r)
               & (points[:, 1] <= y1 - r))
    mc = MapCorners.of(state.map)
    return ok & (edge_clearance(points, mc) >= r) & ~inside_obstacle(points, mc)
