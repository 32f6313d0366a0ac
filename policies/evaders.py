"""Scripted evaders: to-corner, tangent escape (the corner game's best response) and waypoints.

World frame and units as in `vistrack.envs.state`; "local" means a corner's solver frame
(vertex at O, obstacle between polar angles -theta_o and 0, see `vistrack.policies.corner`).
All are privileged: they read the map and both positions from the `WorldState`. The random
evader is `vistrack.policies.scripted.RandomPolicy`.

* `ToCornerEvader` ("to-corner"): among the convex vertices it sees, picks the nearest one
  that the pursuer cannot see around (the pursuer is not in that corner's S*), runs straight
  at it and slips round it into the pursuer's shadow (`around_heading`). With no such vertex
  it runs straight away from the pursuer.
* `TangentEvader` ("tangent"): the analytic best response in the corner game. Every step it
  solves the game from the current positions and runs at full speed to the point where its
  reachable disc of radius v_e T* touches the terminal line: the tangent point from O at polar
  angle psi_e + alpha (pursuer in U; psi_e - alpha in L) and distance R_e cos(alpha),
  alpha = asin(v_e T* / R_e), which it reaches exactly at T* along the disc's radius (against
  the optimal pursuer LOS breaks there). On the corner map the game is the exact one (the
  solve is shared with the corner pursuer of the same step; where the tabulated game of
  `corner.table` is sure of T* = inf (all 8 surrounding nodes inf), the solve is skipped).
  Elsewhere every convex vertex seen by both is a local corner (`Corner.from_polygon`), solved
  in the tabulated game; it escapes through the one with the least finite T* below the race
  time R_e / v_e (ties to the nearest). When no corner offers such an escape (the pursuer wins
  everywhere, or the race to O is the evader's best play: T* = R_e / v_e) it runs to the
  nearest shared vertex and round it (`around_heading`); with no shared vertex it runs away.
* `WaypointEvader` ("waypoints"): the paper's predefined path, unknown to the pursuer; given
  waypoints (world coordinates) or, by default, a seeded random cycle of points in free space
  whose straight legs cross no obstacle. It visits them in order, forever.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from vistrack.envs.state import TrackingMap, WorldState
from vistrack.policies.base import heading_to_action
from vistrack.policies.corner import Corner
from vistrack.policies.corner.table import table
from vistrack.policies.corner_pursuer import exact_corner, solve_memo
from vistrack.policies.fields import solve_local
from vistrack.policies.map_corners import (
    MapCorners,
    edge_clearance,
    inside_obstacle,
    polar,
    segments_clear,
    vertices_visible,
)

TWO_PI = 2 * math.pi


def _u(angle: float) -> np.ndarray:
    return np.array([math.cos(angle), math.sin(angle)])


def _players(state: WorldState, agent: str) -> tuple[np.ndarray, np.ndarray, float, float]:
    e = np.asarray(state.positions[agent], dtype=np.float64)
    pursuer = min(state.pursuers, key=lambda a: float(np.hypot(*(state.positions[a] - e))))
    return (np.asarray(state.positions[pursuer], dtype=np.float64), e,
            float(state.max_speeds[pursuer]), float(state.max_speeds[agent]))


def _free_angle(psi: float, wedge_angle: float) -> float:
    """A polar angle wrapped to (-theta_o, 2 pi - theta_o] (the obstacle's range is negative)."""
    return psi - TWO_PI if psi > TWO_PI - wedge_angle else psi


def around_heading(corner: Corner, p: np.ndarray, e: np.ndarray, clearance: float) -> np.ndarray:
    """World unit heading that takes the evader to the corner and round it into the shadow.

    In the local frame the target is the point at distance `clearance` from O in the middle of
    the sector hidden from the pursuer (polar angles beyond psi_p + pi for a pursuer on the
    upper side, below psi_p - pi on the lower side; hugging the far edge when the pursuer is in
    S*). The evader heads straight there when within a quarter turn of it, else to the point a
    quarter turn nearer at the same clearance: far away that is straight at the vertex, close
    by it orbits the vertex through free space.
    """
    theta = corner.wedge_angle
    top = TWO_PI - theta
    p_loc, e_loc = corner.to_local(p), corner.to_local(e)
    psi_p = _free_angle(float(polar(p_loc)), theta)
    psi_e = min(max(_free_angle(float(polar(e_loc)), theta), 0.0), top)
    margin = min(math.pi / 6, 0.25 * top)  # clearance * sin(margin) >= 1.5 radii: off the edges
    if psi_p <= math.pi - theta / 2:  # upper side: the shadow lies towards the lower edge
        start = max(psi_p, 0.0) + math.pi
        target = min(max((start + top) / 2, start), top - margin)
    else:
        start = min(psi_p, top) - math.pi
        target = max(min(start / 2, start), margin)
    step = target - psi_e
    if abs(step) > math.pi / 2:
        goal = clearance * _u(psi_e + math.copysign(math.pi / 2, step))
    else:
        goal = clearance * _u(target)
    d = goal - e_loc
    n = float(np.hypot(*d))
    return corner.vec_to_world(d / n) if n > 0 else corner.vec_to_world(_u(target))


def _clearance(state: WorldState) -> float:
    return max(3.0 * float(state.radius), 0.05)


def _away(p: np.ndarray, e: np.ndarray) -> np.ndarray:
    return heading_to_action(e - p)


@dataclass
class ToCornerEvader:
    """Runs to the nearest corner the pursuer cannot see around, then round it."""

    agent: str

    def reset(self, seed: int | None = None) -> None:
        return None

    def act(self, obs: np.ndarray, state: WorldState) -> np.ndarray:
        p, e, _, _ = _players(state, self.agent)
        mc = MapCorners.of(state.map)
        if len(mc.vertices) == 0:
            return _away(p, e)
        seen = vertices_visible(e[None], mc)[0]
        p_sees = vertices_visible(p[None], mc)[0]
        psi = polar(mc.to_local(np.broadcast_to(p, mc.vertices.shape), np.arange(len(mc.vertices))))
        in_star = p_sees & (psi >= np.pi - mc.wedge) & (psi <= np.pi)
        ok = seen & ~in_star
        if not ok.any():
            return _away(p, e)
        d = np.where(ok, np.hypot(*(mc.vertices - e).T), np.inf)
        corner = mc.corners[int(np.argmin(d))]
        return heading_to_action(around_heading(corner, p, e, _clearance(state)))


def tangent_point(p_loc: np.ndarray, e_loc: np.ndarray, time: float, v_e: float,
                  wedge_angle: float) -> np.ndarray:
    """Local point where the evader's disc of radius v_e * time touches the terminal line."""
    r_e = float(np.hypot(*e_loc))
    alpha = math.asin(min(1.0, v_e * time / r_e)) if r_e > 0 else math.pi / 2
    psi_e = float(polar(e_loc))
    return r_e * math.cos(alpha) * _u(psi_e + escape_side(p_loc, wedge_angle) * alpha)


def escape_side(p_loc: np.ndarray, wedge_angle: float) -> float:
    """+1 (escape counter-clockwise, pursuer on the upper side U) or -1 (pursuer on the lower side L)."""
    psi_p = _free_angle(float(polar(p_loc)), wedge_angle)
    return 1.0 if psi_p < math.pi - wedge_angle / 2 else -1.0


@dataclass
class TangentEvader:
    """Runs to where its reachable disc touches the terminal line (see the module docstring)."""

    agent: str

    def reset(self, seed: int | None = None) -> None:
        return None

    def act(self, obs: np.ndarray, state: WorldState) -> np.ndarray:
        p, e, v_p, v_e = _players(state, self.agent)
        exact = exact_corner(state.map)
        if exact is not None:  # the corner map: the exact game (shared with the corner pursuer)
            p_ex, e_ex = exact.to_local(p), exact.to_local(e)  # the solver's frame (the map's may be moved)
            sure = bool(table(exact.wedge_angle, v_e / v_p).surely_wins(p_ex, e_ex)[0])
            return exact_escape_action(exact, p, e, p_ex, e_ex, v_p, v_e, _clearance(state), sure)
        # elsewhere: every corner seen by both, from the tabulated game
        mc = MapCorners.of(state.map)
        loc = solve_local(mc, p[None], e, v_p=v_p, v_e=v_e)
        corners = [mc.corners[k] for k in loc.corner]
        # the table keeps no strategies: a finite T* below the race time R_e / v_e is a
        # class-1/2 escape through the terminal line, T* = R_e / v_e is the race to O
        r_e = np.hypot(*(e - mc.vertices[loc.corner]).T)
        tangent = np.isfinite(loc.time) & (loc.time < 0.999 * r_e / v_e)
        return escape_action(corners, loc.time, tangent, p, e, v_e, _clearance(state))


def exact_escape_action(corner: Corner, p: np.ndarray, e: np.ndarray, p_ex: np.ndarray, e_ex: np.ndarray,
                        v_p: float, v_e: float, clearance: float, surely_wins: bool) -> np.ndarray:
    """`TangentEvader`'s action on the corner map (`corner` the solver's frame; p_ex, e_ex the players
    in it): the exact game, solved unless the tabulated game is sure of T* = inf (`surely_wins`: all
    8 surrounding nodes inf, deep inside the pursuer's winning region; the race it is)."""
    if surely_wins:
        time, tangent = np.array([math.inf]), np.zeros(1, dtype=bool)
    else:
        try:
            sol = solve_memo(p_ex, e_ex, wedge_angle=corner.wedge_angle, v_p=v_p, v_e=v_e)
        except ValueError:  # a player on the obstacle's boundary up to roundoff
            return _away(p, e)
        except RuntimeError:  # the solver found no strategy (its bug): go round the corner
            return heading_to_action(around_heading(corner, p, e, clearance))
        time = np.array([sol.time])
        tangent = np.array([sol.strategy in ("class1", "class2") and 0 < sol.time < math.inf])
    return escape_action([corner], time, tangent, p, e, v_e, clearance)


def escape_action(corners: list[Corner], time: np.ndarray, tangent: np.ndarray, p: np.ndarray, e: np.ndarray,
                  v_e: float, clearance: float) -> np.ndarray:
    """`TangentEvader`'s action from its corners' games: to the tangent point of the least finite
    escape time (ties to the nearest corner), else round the nearest corner, else away."""
    if not corners:
        return _away(p, e)
    e_loc = np.array([c.to_local(e) for c in corners])
    dist = np.hypot(*e_loc.T)
    if tangent.any():
        k = int(np.lexsort((dist, np.where(tangent, time, np.inf)))[0])
        c = corners[k]
        p_loc = c.to_local(p)
        goal = tangent_point(p_loc, e_loc[k], float(time[k]), v_e, c.wedge_angle)
        d = goal - e_loc[k]
        if np.hypot(*d) <= 1e-9 * max(1.0, dist[k]):  # on the line: step across it
            d = escape_side(p_loc, c.wedge_angle) * np.array([-e_loc[k][1], e_loc[k][0]])
        return heading_to_action(c.vec_to_world(d))
    k = int(np.argmin(dist))  # the race (or the pursuer in S*): round the nearest corner
    return heading_to_action(around_heading(corners[k], p, e, clearance))


@dataclass
class WaypointEvader:
    """Follows a fixed path (the pursuer does not know it), cycling through its waypoints.

    Attributes:
        agent: the evader it drives.
        waypoints: world (x, y) points; None draws a seeded random cycle at the first step.
        n_random: number of random waypoints when `waypoints` is None.
    """

    agent: str
    waypoints: Sequence[Sequence[float]] | None = None
    n_random: int = 6
    _path: np.ndarray | None = field(default=None, init=False, repr=False)
    _next: int = field(default=0, init=False, repr=False)
    _rng: np.random.Generator = field(default_factory=lambda: np.random.default_rng(0), init=False, repr=False)

    def __post_init__(self) -> None:
        if self.waypoints is not None:
            pts = np.asarray(self.waypoints, dtype=np.float64)
            if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) == 0 or not np.all(np.isfinite(pts)):
                raise ValueError(f"waypoints must be a non-empty list of finite (x, y) pairs, got {self.waypoints!r}")
        if self.n_random < 1:
            raise ValueError(f"n_random must be >= 1, got {self.n_random}")

    def reset(self, seed: int | None = None) -> None:
        self._rng = np.random.default_rng(seed)
        self._path = None if self.waypoints is None else np.asarray(self.waypoints, dtype=np.float64)
        self._next = 0

    def act(self, obs: np.ndarray, state: WorldState) -> np.ndarray:
        e = np.asarray(state.positions[self.agent], dtype=np.float64)
        if self._path is None:
            self._path = random_path(state.map, e, self.n_random, self._rng, 2.0 * float(state.radius))
        step = float(state.max_speeds[self.agent]) * float(state.dt)
        d = self._path[self._next] - e
        dist = float(np.hypot(*d))
        if dist <= max(step, 1e-9):
            self._next = (self._next + 1) % len(self._path)
            if dist <= 1e-9:
                d = self._path[self._next] - e
                dist = float(np.hypot(*d))
        return heading_to_action(d, min(1.0, dist / step) if step > 0 else 1.0)


def sampling_box(tracking_map: TrackingMap, around: np.ndarray) -> tuple[float, float, float, float]:
    """Where random waypoints are drawn: the bounds, else the spawn boxes, else around the start."""
    if tracking_map.bounds is not None:
        return tuple(map(float, tracking_map.bounds))  # type: ignore[return-value]
    if tracking_map.spawn:
        boxes = np.array(list(tracking_map.spawn.values()), dtype=np.float64)
        return (float(boxes[:, 0].min()), float(boxes[:, 1].min()), float(boxes[:, 2].max()),
                float(boxes[:, 3].max()))
    return (float(around[0]) - 5.0, float(around[1]) - 5.0, float(around[0]) + 5.0, float(around[1]) + 5.0)


def random_path(tracking_map: TrackingMap, start: np.ndarray, n: int, rng: np.random.Generator,
                clearance: float) -> np.ndarray:
    """n random free points, each reachable from the previous one (from `start`) in a straight line."""
    mc = MapCorners.of(tracking_map)
    x0, y0, x1, y1 = sampling_box(tracking_map, start)
    pad = clearance
    path: list[np.ndarray] = []
    here = np.asarray(start, dtype=np.float64)
    for _ in range(n):
        for _attempt in range(50):
            cand = rng.uniform([x0 + pad, y0 + pad], [x1 - pad, y1 - pad], size=(64, 2))
            ok = (~inside_obstacle(cand, mc) & (edge_clearance(cand, mc) >= clearance)
                  & segments_clear(np.broadcast_to(here, cand.shape), cand, mc))
            if ok.any():
                here = cand[int(np.argmax(ok))]
                break
        else:  # boxed in: stay put rather than drive into a wall
            here = here.copy()
        path.append(here)
    return np.array(path)
