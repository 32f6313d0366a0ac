"""The team assignment's two small optimisation problems, as array operations over many problems.

Used by the scalar `vistrack.policies.team.assign` (one world) and the batched
`vistrack.policies.batch.team_assign` (every world at once) alike, so that both break ties the same
way and give the same assignment. Indices: W problems (a world, or a (world, evader) pair), n
pursuers, m evaders (in agent order, escaped ones included and masked out), M convex corners.

* `assign_evaders`: stage 1, every pursuer to an evader in play. Balanced (the live evaders'
  pursuer counts differ by at most one; with fewer pursuers than evaders each evader gets at most
  one) and, among balanced assignments, least total cost (the scalar module's cost: the distance
  from pursuer to evader). For small teams (m^n <= `ENUMERATE_MAX`) every map from pursuers to
  evaders is enumerated as one (P, n) array in `itertools.product` order and the first of the
  cheapest valid ones is taken; larger teams loop over the problems with
  `scipy.optimize.linear_sum_assignment` (`assign_evaders_lsa`).
* `assign_corners`: stage 2, one evader's group of pursuers to its most dangerous escape corners
  (the scalar module's docstring says which and at what cost). For n <= `PERMUTE_MAX` pursuers
  every permutation of slots is enumerated (in `itertools.permutations` order, first cheapest
  valid one taken); larger groups loop with `linear_sum_assignment`.

Both are checked against brute force over every assignment (`tests/policies/test_team.py`).
"""

from __future__ import annotations

import itertools
import math
from functools import lru_cache

import numpy as np
from scipy.optimize import linear_sum_assignment

NEAR = 1e-3
"""s per m: the stage-2 tie-break towards the nearer pursuer on a corner nobody sees."""
NO_GAME = 1e9
"""Stage-2 cost of a corner a pursuer has no local game at (it does not see the corner)."""
UNSEEN = 1e6
"""Stage-2 cost of covering a corner none of the evader's pursuers sees (above any 1 / T of a
game, below `NO_GAME`), plus `NEAR` per metre to the evader."""
ENUMERATE_MAX = 256
"""Stage 1 enumerates the m^n maps from pursuers to evaders up to this many."""
PERMUTE_MAX = 4
"""Stage 2 enumerates the n! slot permutations up to this many pursuers."""


@lru_cache(maxsize=32)
def _maps(n: int, m: int) -> np.ndarray:
    """(m^n, n) every map from n pursuers to m evaders, in `itertools.product` order."""
    return np.array(list(itertools.product(range(m), repeat=n)), dtype=np.int64).reshape(-1, n)


@lru_cache(maxsize=8)
def _perms(n: int) -> np.ndarray:
    """(n!, n) every permutation of n slots, in `itertools.permutations` order."""
    return np.array(list(itertools.permutations(range(n))), dtype=np.int64).reshape(-1, n)


def assign_evaders(cost: np.ndarray, live: np.ndarray) -> np.ndarray:
    """Stage 1: (W, n, m) costs and (W, m) evaders in play -> (W, n) evader of each pursuer.

    Balanced over the live evaders, least total cost; 0 for every pursuer where no evader is live.
    """
    cost = np.asarray(cost, dtype=np.float64)
    live = np.asarray(live, dtype=bool)
    w, n, m = cost.shape
    if m ** n > ENUMERATE_MAX:
        return assign_evaders_lsa(cost, live)
    maps = _maps(n, m)                                                   # (P, n)
    counts = (maps[:, :, None] == np.arange(m)).sum(axis=1)             # (P, m)
    on_live = live[:, maps].all(axis=2)                                  # (W, P)
    big = np.where(live[:, None, :], counts[None], -1)
    small = np.where(live[:, None, :], counts[None], n + 1)
    valid = on_live & (big.max(axis=2) - small.min(axis=2) <= 1)
    total = np.zeros((w, len(maps)))
    for i in range(n):                                                   # fixed summation order
        total += cost[:, i, :][:, maps[:, i]]
    best = np.argmin(np.where(valid, total, np.inf), axis=1)
    out = maps[best]
    out[~valid.any(axis=1)] = 0
    return out


def assign_evaders_lsa(cost: np.ndarray, live: np.ndarray) -> np.ndarray:
    """`assign_evaders` for large teams: one `linear_sum_assignment` per problem, on ceil(n / k)
    slots per live evader (k of them), slot r weighted so that every evader's r-th slot fills
    before any (r + 1)-th one."""
    w, n, _ = cost.shape
    out = np.zeros((w, n), dtype=np.int64)
    for r in range(w):
        cols = np.flatnonzero(live[r])
        if not len(cols):
            continue
        g = -cost[r][:, cols]
        slots = math.ceil(n / len(cols))
        bonus = (float(np.abs(g).sum()) + 1.0) * 2.0
        score = np.concatenate([g + (slots - s) * bonus for s in range(slots)], axis=1)
        rows, picked = linear_sum_assignment(score, maximize=True)
        out[r, rows] = cols[picked % len(cols)]
    return out


def corner_costs(times: np.ndarray, chosen: np.ndarray, seen: np.ndarray, dist: np.ndarray) -> np.ndarray:
    """(W, n, S) stage-2 cost of pursuer i on chosen corner s: 1 / T (0 for T = inf), `NO_GAME`
    without a local game, `UNSEEN` + `NEAR` * distance on a corner none of the group sees."""
    t = np.take_along_axis(times, chosen[:, None, :], axis=2)              # (W, n, S)
    with np.errstate(divide="ignore"):
        cost = np.where(t > 0, 1.0 / np.where(t > 0, t, 1.0), NO_GAME)
    cost = np.where(np.isinf(t), 0.0, cost)
    unseen = ~seen                                                          # (W, S)
    return np.where(unseen[:, None, :], UNSEEN + NEAR * dist[:, :, None], cost)


def danger_order(times: np.ndarray, group: np.ndarray, arrival: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Corners by danger for each problem: (W, M) order (candidates first, least danger first,
    ties by index), (W,) number of candidates, (W, M) has a local game for some group member."""
    w, _, big_m = times.shape
    t = np.where(group[:, :, None], times, 0.0)
    has = (t > 0).any(axis=1)
    danger = np.where(has, t.max(axis=1), np.inf)
    if arrival is not None:
        danger = np.where(has, danger, arrival)
    cand = np.isfinite(danger) | has
    # one stable sort of one key in the order of (not a candidate, danger, index): a candidate's
    # finite danger as is, a candidate's inf (a pursuer wins there) as the largest finite float,
    # a non-candidate (danger inf) as inf; the stable sort keeps the index order among equals
    key = np.where(cand, np.where(np.isinf(danger), np.finfo(np.float64).max, danger), np.inf)
    order = np.argsort(key, axis=-1, kind="stable")
    return np.asarray(order), np.asarray(cand.sum(axis=1)), np.asarray(has)


def assign_corners(times: np.ndarray, group: np.ndarray, arrival: np.ndarray | None = None,
                   dist: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Stage 2 for W (world, evader) problems: each evader's pursuers to its corners.

    Args:
        times: (W, n, M) T[i, c] of every pursuer against the problem's evader (0: no local game).
        group: (W, n) the pursuers of that evader (stage 1).
        arrival: (W, M) the evader's time to each corner it sees (inf elsewhere); None: only the
            corners with a local game are escape corners.
        dist: (W, n) m from each pursuer to the evader (the unseen corners' tie-break).

    Returns:
        (W, n) corner of each pursuer (-1: none, or not in the group), (W, n) lead, (W, n) chase.
    """
    times = np.asarray(times, dtype=np.float64)
    group = np.asarray(group, dtype=bool)
    w, n, big_m = times.shape
    dist = np.zeros((w, n)) if dist is None else np.asarray(dist, dtype=np.float64)
    corner = np.full((w, n), -1, dtype=np.int64)
    lead = np.zeros((w, n), dtype=bool)
    chase = np.zeros((w, n), dtype=bool)
    s_count = min(n, big_m)
    if not s_count or not w:
        return corner, _first_member(group, lead), chase
    order, n_cand, has = danger_order(times, group, arrival)
    chosen = order[:, :s_count]                                             # (W, S)
    k = group.sum(axis=1)
    c = np.minimum(np.minimum(k, n_cand), s_count)                          # corners covered
    seen = np.take_along_axis(has, chosen, axis=1)
    cost = corner_costs(times, chosen, seen, dist)
    slot = _best_slots(cost, group, c) if n <= PERMUTE_MAX else _lsa_slots(cost, group, c)
    used = group & (slot >= 0)
    safe = np.where(used, slot, 0)
    corner = np.where(used, np.take_along_axis(chosen, safe, axis=1), -1)
    chase = used & ~np.take_along_axis(seen, safe, axis=1)
    s_idx = np.arange(s_count)[None, :]
    game_slot = np.where(seen & (s_idx < c[:, None]), s_idx, s_count).min(axis=1)   # most dangerous with a game
    lead = used & (slot == game_slot[:, None])
    return corner, _first_member(group, lead), chase


def _first_member(group: np.ndarray, lead: np.ndarray) -> np.ndarray:
    """Without a pursuer on a corner with a local game, the group's first pursuer leads."""
    none = ~lead.any(axis=1) & group.any(axis=1)
    first = np.argmax(group, axis=1)
    lead = lead.copy()
    lead[np.flatnonzero(none), first[none]] = True
    return lead


def _best_slots(cost: np.ndarray, group: np.ndarray, c: np.ndarray) -> np.ndarray:
    """(W, n) slot of each group pursuer (-1: none) by enumerating slot permutations: pursuer of
    rank r (its place among the group, index order) takes slot perm[r]; slots >= c mean no corner;
    valid when every slot < c is taken; least total cost, first in `itertools.permutations` order."""
    w, n, s_count = cost.shape
    perms = _perms(n)                                                       # (P, n)
    rank = np.maximum(np.cumsum(group, axis=1) - 1, 0)                      # (W, n)
    slot = perms[:, rank].transpose(1, 0, 2)                                # (W, P, n)
    used = group[:, None, :] & (slot < c[:, None, None])
    valid = used.sum(axis=2) == c[:, None]
    safe = np.minimum(slot, s_count - 1)
    each = np.take_along_axis(np.broadcast_to(cost[:, None], (w, len(perms), n, s_count)),
                              safe[..., None], axis=3)[..., 0]             # (W, P, n)
    total = np.zeros((w, len(perms)))
    for i in range(n):                                                      # fixed summation order
        total += np.where(used[:, :, i], each[:, :, i], 0.0)
    best = np.argmin(np.where(valid, total, np.inf), axis=1)
    pick = np.arange(w)
    return np.where(used[pick, best], slot[pick, best], -1)


def _lsa_slots(cost: np.ndarray, group: np.ndarray, c: np.ndarray) -> np.ndarray:
    """`_best_slots` for large groups: one `linear_sum_assignment` per problem."""
    w, n, _ = cost.shape
    out = np.full((w, n), -1, dtype=np.int64)
    for r in range(w):
        rows = np.flatnonzero(group[r])
        if not len(rows) or not c[r]:
            continue
        got_rows, got_cols = linear_sum_assignment(cost[r][np.ix_(rows, np.arange(c[r]))])
        out[r, rows[got_rows]] = got_cols
    return out
