"""Team assignment: pursuers to (evader, escape corner) pairs by the corner game's tracking times.

World frame and units as in `vistrack.envs.state`. The assignment is a pure function of the
shared `WorldState` (and the parameters), so every pursuer of a team computes the same one on
its own: the coordination is decentralised and the `Policy` protocol is unchanged.

The local games are those of the pursuit fields (`vistrack.policies.fields.solve_local`): for
pursuer i, evader e and a convex corner c that both see, T[i, e, c] is the corner game's
tracking time at c (the tabulated game; inf: i wins around c). Corners whose local game is
hidden or on an obstacle are not escape corners of that pair, as in the fields.

Stage 1, pursuers to evaders: balanced (the evaders' pursuer counts differ by at most one; with
fewer pursuers than evaders each evader gets at most one) and, among balanced assignments, the
least total distance from each pursuer to its evader (`team_solve.assign_evaders`). Why not the
corner game here: the first version scored a pursuer by its worst local game against the evader
and assigned by the largest sum; that score is blind to the corners the evader sees and no pursuer
does (no local game), which most evaders have (in 146 of 200 pillars starts `team-split` picks
one), and in 3 x 2 on pillars it sent the pursuer nearest to an evader to the other one: 13 points
fewer evaders tracked at the end than independent pursuers against `team-split`, where the
distance keeps 3.5-4 points more (100 paired starts, `scripts/team_goals.py`; docs/teams.md).

Stage 2, each evader's pursuers to its corners. The evader's escape corners are the convex
corners it sees: those with a local game for some of its pursuers, ranked by danger D[c] = max
over its pursuers of T[i, e, c] (the best the group can do there), and the *unseen* ones, which
none of its pursuers sees (no local game: the fields ignore them, yet an evader that rounds one
is likely lost to all), ranked by the evader's time to reach them, D[c] = |e - c| / v_e. Smallest
D first (ties by corner index), the k most dangerous (k = its number of pursuers) are covered,
each by one pursuer, minimising sum 1 / T[i, e, c] (the paper's time weights: a corner where a
pursuer tracks for long costs little; T = 0, no local game for that pursuer, costs `NO_GAME`; an
unseen corner costs `UNSEEN` plus `NEAR` per metre between the pursuer and the evader, so the
nearest free pursuer takes it). Pursuers left over get no corner. The pursuer on the most
dangerous corner with a local game (or the first pursuer, without one) is the evader's lead
(`Assignment.lead`): it keeps the evader's whole field, so a team never tracks worse than its
lead alone would; the others leave the corners their teammates cover to them, and one that
covers an unseen corner heads straight for the evader (`Assignment.chase`): the segment to it is
clear (they see each other) and its end sees that corner.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vistrack.envs.state import WorldState
from vistrack.policies import team_solve
from vistrack.policies.fields import solve_local
from vistrack.policies.map_corners import MapCorners, vertices_visible
from vistrack.policies.team_solve import NEAR, NO_GAME, UNSEEN

__all__ = ["NEAR", "NO_GAME", "UNSEEN", "Assignment", "assign", "assign_shared", "evader_arrival", "tracking_times"]


@dataclass(frozen=True)
class Assignment:
    """One team decision.

    Attributes:
        evader: pursuer id -> the evader it tracks.
        corner: pursuer id -> the index (into `MapCorners.vertices`) of the escape corner it
            covers, or -1 (no corner: it follows its evader's whole field).
        times: evader id -> (n, M) tracking times T[i, e, c] of every pursuer (rows in
            `state.pursuers` order) at every corner (0: no local game).
        lead: evader id -> its lead pursuer (on its most dangerous corner with a local game; its
            first pursuer without one); evaders without pursuers are left out.
        chase: the pursuers that cover a corner none of their evader's pursuers sees (they head
            for the evader).
    """

    evader: dict[str, str]
    corner: dict[str, int]
    times: dict[str, np.ndarray]
    lead: dict[str, str]
    chase: frozenset[str] = frozenset()


def tracking_times(state: WorldState, mc: MapCorners, evader: str) -> np.ndarray:
    """(n, M) T[i, c] of every pursuer against `evader` at every corner; 0 where no local game."""
    pursuers = state.pursuers
    p = np.array([state.positions[a] for a in pursuers], dtype=np.float64).reshape(-1, 2)
    v_p = float(state.max_speeds[pursuers[0]])
    loc = solve_local(mc, p, state.positions[evader], v_p=v_p, v_e=float(state.max_speeds[evader]))
    out = np.zeros((len(pursuers), len(mc.vertices)))
    out[loc.point, loc.corner] = loc.time
    return out


_last: list[tuple[WorldState, Assignment]] = []


def assign_shared(state: WorldState) -> Assignment:
    """`assign`, computed once per snapshot: teammates handed the same `WorldState` object (as
    `vistrack.policies.play` does) reuse the last answer instead of recomputing the same one."""
    if _last and _last[0][0] is state:
        return _last[0][1]
    out = assign(state)
    _last[:] = [(state, out)]
    return out


def assign(state: WorldState) -> Assignment:
    """The team decision for `state` (see the module docstring); the same for every pursuer.

    Runs the batched module's arrays with one world (`team_solve`), so scalar and batched
    assignments break ties the same way."""
    mc = MapCorners.of(state.map)
    pursuers = state.pursuers
    every = [a for a in state.positions if a.startswith("evader")]      # agent order, escaped ones too
    live = np.array([e not in state.escaped for e in every])
    times = {e: tracking_times(state, mc, e) for e in state.evaders}
    blank = np.zeros((len(pursuers), len(mc.vertices)))
    t_all = np.stack([times.get(e, blank) for e in every], axis=0)               # (m, n, M)
    p = np.array([state.positions[a] for a in pursuers], dtype=np.float64).reshape(-1, 2)
    dist = np.stack([np.hypot(*(p - state.positions[e]).T) for e in every], axis=0)   # (m, n)
    who = team_solve.assign_evaders(dist.T[None], live[None])[0]
    arrival = np.stack([evader_arrival(mc, state.positions[e], float(state.max_speeds[e])) for e in every])
    group = (who[None, :] == np.arange(len(every))[:, None]) & live[:, None]      # (m, n)
    corner, lead, chase = team_solve.assign_corners(t_all, group, arrival, dist)
    return Assignment(
        evader={a: every[who[i]] for i, a in enumerate(pursuers)},
        corner={a: int(np.where(group[:, i], corner[:, i], -1).max()) for i, a in enumerate(pursuers)},
        times=times,
        lead={e: pursuers[int(np.flatnonzero(lead[j])[0])] for j, e in enumerate(every) if lead[j].any()},
        chase=frozenset(a for i, a in enumerate(pursuers) if chase[:, i].any()),
    )


def evader_arrival(mc: MapCorners, evader: np.ndarray, v_e: float) -> np.ndarray:
    """(M,) the evader's straight-line time to each convex corner it sees (s), inf elsewhere."""
    e = np.asarray(evader, dtype=np.float64).reshape(1, 2)
    seen = vertices_visible(e, mc)[0]
    d = np.hypot(mc.vertices[:, 0] - e[0, 0], mc.vertices[:, 1] - e[0, 1])
    return np.where(seen, d / v_e, np.inf)
