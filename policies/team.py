"""Team assignment: pursuers to (evader, escape corner) pairs by the corner game's tracking times.

World frame and units as in `vistrack.envs.state`. The assignment is a pure function of the
shared `WorldState` (and the parameters), so every pursuer of a team computes the same one on
its own: the coordination is decentralised and the `Policy` protocol is unchanged.

The local games are those of the pursuit fields (`vistrack.policies.fields.solve_local`): for
pursuer i, evader e and a convex corner c that both see, T[i, e, c] is the corner game's
tracking time at c (the tabulated game; inf: i wins around c). Corners whose local game is
hidden or on an obstacle are not escape corners of that pair, as in the fields.

Stage 1, pursuers to evaders. g[i, e] = min over e's escape corners (those with a local game
for i) of min(T[i, e, c], horizon): the time i can guarantee against e's best escape; horizon
when i has no local game with e but sees it (no escape corner in sight), 0 when it does not see
e; ties (e.g. several pursuers that win everywhere, all at the horizon) go to the nearer
pursuer: g is lowered by `NEAR` s per metre between them. The assignment is balanced (the evaders' pursuer counts differ by at most one; with fewer
pursuers than evaders each evader gets at most one) and, among balanced ones, maximises the
sum of g: `scipy.optimize.linear_sum_assignment` on ceil(n / m) slots per evader, slot r
weighted by a bonus (R - r) * B with B larger than any possible sum of g, so filling every
evader's r-th slot before any (r+1)-th one always wins.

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

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from vistrack.envs.state import WorldState
from vistrack.policies.fields import solve_local
from vistrack.policies.map_corners import MapCorners, vertices_visible

HORIZON = 60.0
"""s: tracking times are capped here (inf = the pursuer wins around that corner)."""
NEAR = 1e-3
"""s per m: stage 1's tie-break towards the nearer pursuer."""
NO_GAME = 1e9
"""Stage-2 cost of a corner a pursuer has no local game at (it does not see the corner)."""
UNSEEN = 1e6
"""Stage-2 cost of covering a corner none of the evader's pursuers sees (above any 1 / T of a
game, below `NO_GAME`), plus `NEAR` per metre to the evader."""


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


def guarantee(times: np.ndarray, sees: np.ndarray, horizon: float = HORIZON) -> np.ndarray:
    """Stage 1's g[i] for one evader: (n, M) times and (n,) sight -> (n,) capped guarantees."""
    capped = np.minimum(times, horizon)
    has = times > 0
    worst = np.where(has, capped, np.inf).min(axis=1)
    return np.where(has.any(axis=1), worst, np.where(sees, horizon, 0.0))


def assign_evaders(g: np.ndarray) -> np.ndarray:
    """Stage 1: (n, m) guarantees -> (n,) evader index of each pursuer (balanced, max sum g)."""
    n, m = g.shape
    slots = math.ceil(n / m)
    bonus = (float(np.abs(g).sum()) + 1.0) * 2.0
    score = np.concatenate([g + (slots - r) * bonus for r in range(slots)], axis=1)  # column r*m + e
    rows, cols = linear_sum_assignment(score, maximize=True)
    out = np.empty(n, dtype=np.int64)
    out[rows] = cols % m
    return out


def assign_corners(times: np.ndarray, arrival: np.ndarray | None = None,
                   dist: np.ndarray | None = None) -> tuple[np.ndarray, int, np.ndarray]:
    """Stage 2 for one evader: (k, M) times of its pursuers -> (k,) corner of each (or -1), the
    row of the lead, and (k,) which rows cover an unseen corner.

    Args:
        times: (k, M) T[i, c] of its pursuers (0: no local game).
        arrival: (M,) the evader's time to reach each corner it sees (s), inf where it does not
            see the corner; None: no unseen corners are considered (only the games).
        dist: (k,) m between each pursuer and the evader (for the unseen corners' tie-break).
    """
    k = len(times)
    has = np.asarray((times > 0).any(axis=0), dtype=bool)
    danger = np.where(has, times.max(axis=0), np.inf)
    if arrival is not None:
        danger = np.where(has, danger, arrival)
    corners = np.flatnonzero(np.isfinite(danger) | has)
    out = np.full(k, -1, dtype=np.int64)
    chase = np.zeros(k, dtype=bool)
    if not len(corners) or not k:
        return out, 0, chase
    chosen = corners[np.lexsort((corners, danger[corners]))[:k]]
    t = times[:, chosen]
    with np.errstate(divide="ignore"):
        cost = np.where(t > 0, 1.0 / t, NO_GAME)          # 1 / inf = 0
    unseen = ~has[chosen]
    near = np.zeros(k) if dist is None else NEAR * np.asarray(dist, dtype=np.float64)
    cost[:, unseen] = UNSEEN + near[:, None]
    rows, cols = linear_sum_assignment(cost)
    out[rows] = chosen[cols]
    chase[rows] = unseen[cols]
    games = chosen[~unseen]
    lead = int(np.flatnonzero(out == games[0])[0]) if len(games) else 0
    return out, lead, chase


_last: list[tuple[WorldState, float, Assignment]] = []


def assign_shared(state: WorldState, horizon: float = HORIZON) -> Assignment:
    """`assign`, computed once per snapshot: teammates handed the same `WorldState` object (as
    `vistrack.policies.play` does) reuse the last answer instead of recomputing the same one."""
    if _last and _last[0][0] is state and _last[0][1] == horizon:
        return _last[0][2]
    out = assign(state, horizon)
    _last[:] = [(state, horizon, out)]
    return out


def assign(state: WorldState, horizon: float = HORIZON) -> Assignment:
    """The team decision for `state` (see the module docstring); the same for every pursuer."""
    mc = MapCorners.of(state.map)
    pursuers, evaders = state.pursuers, state.evaders
    times = {e: tracking_times(state, mc, e) for e in evaders}
    sees = {e: np.array([state.sees.get((p, e), True) for p in pursuers]) for e in evaders}
    p = np.array([state.positions[a] for a in pursuers], dtype=np.float64)
    dist = np.stack([np.hypot(*(p - state.positions[e]).T) for e in evaders], axis=1)
    g = np.stack([guarantee(times[e], sees[e], horizon) for e in evaders], axis=1) - NEAR * dist
    who = assign_evaders(g)
    evader = {p: evaders[who[i]] for i, p in enumerate(pursuers)}
    corner: dict[str, int] = {}
    lead: dict[str, str] = {}
    chase: set[str] = set()
    for j, e in enumerate(evaders):
        group = np.flatnonzero(who == j)
        if not len(group):
            continue
        arrival = evader_arrival(mc, state.positions[e], float(state.max_speeds[e]))
        got, first, chasing = assign_corners(times[e][group], arrival, dist[group, j])
        for i, c, ch in zip(group, got, chasing, strict=True):
            corner[pursuers[i]] = int(c)
            if ch:
                chase.add(pursuers[i])
        lead[e] = pursuers[group[first]]
    return Assignment(evader, corner, times, lead, frozenset(chase))


def evader_arrival(mc: MapCorners, evader: np.ndarray, v_e: float) -> np.ndarray:
    """(M,) the evader's straight-line time to each convex corner it sees (s), inf elsewhere."""
    e = np.asarray(evader, dtype=np.float64).reshape(1, 2)
    seen = vertices_visible(e, mc)[0]
    d = np.hypot(mc.vertices[:, 0] - e[0, 0], mc.vertices[:, 1] - e[0, 1])
    return np.where(seen, d / v_e, np.inf)
