"""Team-aware evaders: escape through the corner the pursuers cover worst, and split up ("team-split").

World frame and units as in `vistrack.envs.state`; "local" means a corner's solver frame
(`vistrack.policies.corner`). Privileged: reads the map and every position from the `WorldState`.

The scripted evaders of `vistrack.policies.evaders` play against the nearest pursuer only. Against a
team the evader is lost only when *every* pursuer loses sight, so a corner is as good for it as
the best pursuer there is at keeping it in view. `TeamSplitEvader`, every step:

1. For every convex corner c it sees, the team's cover D[c] = max over the pursuers of T[i, c],
   the corner game's tracking time of pursuer i at c (the pursuit fields' local games,
   `fields.solve_local`; a pursuer that does not see c, so has no local game there, counts 0:
   it does not cover c). inf: some pursuer wins around c.
2. Split up (decentralised, like the team pursuers): the evaders still in play choose in index
   order, each the corner of least cover (ties to the nearest) among those no lower-index teammate
   chose; every evader computes its teammates' choices itself, so nothing is communicated and
   the `Policy` protocol is unchanged. With every corner taken it may share one.
3. Against the corner's best pursuer i* (argmax T[i, c]) it plays `TangentEvader`'s move at that
   corner (`evaders.escape_action`): to the tangent point of its reachable disc when the escape is
   a class-1/2 one, else round the corner into i*'s shadow; when no pursuer sees c it rounds c
   away from the nearest pursuer. With no corner in sight it runs away from the nearest pursuer.

With one pursuer and one evader it is the tangent evader restricted to the corner of least T*
(tangent also takes that one; it differs where tangent prefers a race to O).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vistrack.envs.state import WorldState
from vistrack.policies.evaders import _away, _clearance, escape_action
from vistrack.policies.fields import solve_local
from vistrack.policies.map_corners import MapCorners, vertices_visible


def team_cover(state: WorldState, mc: MapCorners, evader: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(cover D (M,), best pursuer row (M,), times T (n, M)) of `evader`'s corners: D = -1 where
    the evader does not see the corner, else max_i T[i, c] (0 where no pursuer has a local game)."""
    pursuers = state.pursuers
    p = np.array([state.positions[a] for a in pursuers], dtype=np.float64).reshape(-1, 2)
    e = np.asarray(state.positions[evader], dtype=np.float64)
    v_p, v_e = float(state.max_speeds[pursuers[0]]), float(state.max_speeds[evader])
    loc = solve_local(mc, p, e, v_p=v_p, v_e=v_e)
    times = np.zeros((len(p), len(mc.vertices)))
    times[loc.point, loc.corner] = loc.time
    cover = times.max(axis=0)
    cover[~vertices_visible(e[None], mc)[0]] = -1.0
    return cover, times.argmax(axis=0), times


def choose_corners(state: WorldState, mc: MapCorners, upto: str) -> dict[str, tuple[int, np.ndarray, np.ndarray]]:
    """Step 2: (corner, cover, best pursuer row) of each evader in play up to `upto` (index
    order); corner -1: none in sight."""
    taken: set[int] = set()
    out: dict[str, tuple[int, np.ndarray, np.ndarray]] = {}
    for ev in state.evaders:
        cover, best, _ = team_cover(state, mc, ev)
        d = np.hypot(*(mc.vertices - state.positions[ev]).T) if len(mc.vertices) else np.zeros(0)
        seen = cover >= 0
        free = seen & ~np.isin(np.arange(len(cover)), list(taken))
        pool = free if free.any() else seen
        c = int(np.lexsort((d, cover, ~pool))[0]) if pool.any() else -1   # in the pool, least cover, nearest
        out[ev] = (c, cover, best)
        if c >= 0:
            taken.add(c)
        if ev == upto:
            break
    return out


@dataclass
class TeamSplitEvader:
    """Escapes through the corner its pursuers cover worst, teammates on different corners
    (see the module docstring)."""

    agent: str

    def reset(self, seed: int | None = None) -> None:
        return None

    def act(self, obs: np.ndarray, state: WorldState) -> np.ndarray:
        mc = MapCorners.of(state.map)
        e = np.asarray(state.positions[self.agent], dtype=np.float64)
        near = min(state.pursuers, key=lambda a: float(np.hypot(*(state.positions[a] - e))))
        p_near = np.asarray(state.positions[near], dtype=np.float64)
        if not len(mc.vertices) or self.agent not in state.evaders:
            return _away(p_near, e)
        c, cover, best = choose_corners(state, mc, self.agent)[self.agent]
        if c < 0:
            return _away(p_near, e)
        v_e = float(state.max_speeds[self.agent])
        if cover[c] <= 0:  # no pursuer sees the corner: round it away from the nearest one
            return escape_action([mc.corners[c]], np.array([math.inf]), np.zeros(1, dtype=bool), p_near, e, v_e,
                                 _clearance(state))
        p = np.asarray(state.positions[state.pursuers[int(best[c])]], dtype=np.float64)
        t = float(cover[c])
        r_e = float(np.hypot(*(e - mc.vertices[c])))
        tangent = np.array([math.isfinite(t) and t < 0.999 * r_e / v_e])
        return escape_action([mc.corners[c]], np.array([t]), tangent, p, e, v_e, _clearance(state))
