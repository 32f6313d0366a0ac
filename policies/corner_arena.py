"""Whether the env can carry out a corner-game plan: the solver's game is in the unbounded plane
with point players; the env's arena has walls and disc agents.

Frame: plans are `CornerSolution`s in the solver's frame (`vistrack.policies.corner`), mapped to
the world by the map's `Corner`. Used by the corner pursuer (it adopts only realisable plans), the
stress test and the finite-T* starts (`vistrack.policies.starts.finite_starts`), which draw only
starts whose optimal plan is realisable, since T* is no guarantee where it is not.
"""

from __future__ import annotations

import math

import numpy as np

from vistrack.envs.state import TrackingMap
from vistrack.policies.corner import Corner, CornerSolution
from vistrack.policies.map_corners import MapCorners, edge_clearance, inside_obstacle, segment_clearance

ARENA_TOL = 1e-9
"""Relative tolerance (of the positions' scale, in m) of the arena checks: walls and clearance."""


def plan_polyline(sol: CornerSolution, samples: int = 65) -> tuple[np.ndarray, float]:
    """The plan's trajectory as a polyline (solver frame) and how far the curve may stray from it.

    Straight pieces (the stage-1 run, the class-1 or race run, the exit run) are exact: their
    end points. The class-2 ride on l_t is curved: `samples` points, and the largest distance of
    the curve from the chord at the midpoints between them is returned as the stray margin. The
    ride's points and midpoints are evaluated in one pass (`Class2Path.ride_positions`: the same
    curve as `sol.position` to the last bits of its dense output).
    """
    stage2 = sol._stage2
    if stage2 is None or not math.isfinite(sol.switch_time):
        return np.array([sol.position(0.0), sol.position(sol.end_time())]), 0.0
    t1, t_x = stage2.t1, min(stage2.t_x, sol.end_time())
    ride_t = np.linspace(t1, t_x, samples) if t_x > t1 else np.array([t1])
    mid_t = 0.5 * (ride_t[:-1] + ride_t[1:])
    on_ride = stage2.ride_positions(np.concatenate([ride_t, mid_t]))
    if sol._mirror is not None:
        on_ride = on_ride @ sol._mirror.T
    ride, mids = on_ride[:len(ride_t)], on_ride[len(ride_t):]
    tail = [sol.position(sol.end_time())] if sol.end_time() > t_x else []
    pts = np.concatenate([[sol.position(0.0)], ride, np.reshape(tail, (-1, 2))])
    stray = 0.0
    if len(ride_t) > 1:
        chord = ride[1:] - ride[:-1]
        off = mids - ride[:-1]
        length = np.maximum(np.hypot(*chord.T), 1e-300)
        stray = float(np.max(np.abs(chord[:, 0] * off[:, 1] - chord[:, 1] * off[:, 0]) / length, initial=0.0))
    return pts, stray


def plan_realisable(sol: CornerSolution, corner: Corner, tracking_map: TrackingMap, radius: float,
                    samples: int = 65) -> bool:
    """Whether the env can carry out the plan: its whole trajectory stays inside the map's bounds
    and at least `radius` from every obstacle (the env's agents are discs).

    Decided on `plan_polyline` (exact on the straight pieces, the ride with its stray margin):
    the walls of a box by the polyline's vertices (the box is convex), the obstacles by the exact
    distance of each polyline segment to every obstacle edge (`segment_clearance`), both with the
    tolerance ARENA_TOL. The solver's game is in the unbounded plane with point players; a plan
    that runs into a wall of the arena, or through the vertex O itself, cannot be followed by a
    disc agent.
    """
    local, stray = plan_polyline(sol, samples)
    pts = corner.to_world(local)
    slack = ARENA_TOL * max(1.0, float(np.abs(pts).max()))
    need = radius + stray - slack
    if tracking_map.bounds is not None:
        x0, y0, x1, y1 = tracking_map.bounds
        inside = ((pts[:, 0] >= x0 + need) & (pts[:, 0] <= x1 - need) & (pts[:, 1] >= y0 + need)
                  & (pts[:, 1] <= y1 - need))
        if not inside.all():
            return False
    mc = MapCorners.of(tracking_map)
    clear = segment_clearance(pts[:-1], pts[1:], mc) if len(pts) > 1 else edge_clearance(pts, mc)
    return bool(np.all(clear >= need) and not inside_obstacle(pts, mc).any())
