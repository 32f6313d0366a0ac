"""Team assignment: every pursuer computes the same one, each stage is optimal (brute force over
every assignment, for the enumerated small teams and the `linear_sum_assignment` path of large
ones alike), and relabelling pursuers gives an equally good assignment."""

from __future__ import annotations

import copy
import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vistrack.envs.tracking import TrackingEnv
from vistrack.policies import team_solve
from vistrack.policies.registry import make
from vistrack.policies.team import NEAR, NO_GAME, UNSEEN, assign


def random_states(map_name: str, n: int, m: int, count: int):
    env = TrackingEnv(map=map_name, n_pursuers=n, n_evaders=m)
    for seed in range(count):
        env.reset(seed=seed)
        yield env.world_state()


@pytest.mark.parametrize(("map_name", "n", "m"), [("pillars", 2, 1), ("office", 3, 2), ("pillars", 3, 2)])
def test_every_pursuer_computes_the_same_assignment(map_name, n, m):
    for state in random_states(map_name, n, m, 12):
        got = []
        for i in range(n):  # each on its own copy of the snapshot: nothing shared but the world
            pol = make("team-field-time", f"pursuer_{i}")
            pol.act(np.zeros(1), copy.deepcopy(state))
            got.append((pol.last.evader, pol.last.corner))
        assert all(g == got[0] for g in got)
        assert set(got[0][0]) == set(state.pursuers) and set(got[0][0].values()) <= set(state.evaders)


def objective(state, a):
    """Stage 1's total distance and stage 2's sum of 1/T of an assignment (recomputed from its times)."""
    pursuers = state.pursuers
    s1 = sum(float(np.hypot(*(state.positions[p] - state.positions[a.evader[p]]))) for p in pursuers)
    s2 = 0.0
    for i, p in enumerate(pursuers):
        c = a.corner[p]
        if c >= 0:
            t = a.times[a.evader[p]][i, c]
            s2 += NO_GAME if t == 0 else (0.0 if math.isinf(t) else 1.0 / t)
    return s1, s2


def test_relabelled_pursuers_get_an_equally_good_assignment():
    for state in random_states("office", 3, 2, 10):
        swapped = copy.deepcopy(state)
        p = swapped.positions
        p["pursuer_0"], p["pursuer_2"] = p["pursuer_2"].copy(), p["pursuer_0"].copy()
        for e in state.evaders:
            swapped.sees[("pursuer_0", e)], swapped.sees[("pursuer_2", e)] = (state.sees[("pursuer_2", e)],
                                                                               state.sees[("pursuer_0", e)])
        np.testing.assert_allclose(objective(state, assign(state)), objective(swapped, assign(swapped)))


def balanced(counts: list[int], n: int, m: int) -> bool:
    return max(counts) <= 1 if n < m else max(counts) - min(counts) <= 1


@settings(max_examples=80, deadline=None)
@given(st.integers(1, 5), st.integers(1, 4), st.data())
def test_stage_one_is_the_best_balanced_assignment(n, m, data):
    cost = np.array(data.draw(st.lists(st.lists(st.sampled_from([0.0, 0.5, 1.0, 2.5, 7.0, 60.0]),
                                                min_size=m, max_size=m), min_size=n, max_size=n)))
    live = np.array(data.draw(st.lists(st.booleans(), min_size=m, max_size=m)))
    live[data.draw(st.integers(0, m - 1))] = True
    cols = [e for e in range(m) if live[e]]
    best = min(sum(cost[i, f[i]] for i in range(n)) for f in itertools.product(cols, repeat=n)
               if balanced([f.count(e) for e in cols], n, len(cols)))
    for solve in (team_solve.assign_evaders, team_solve.assign_evaders_lsa):   # enumerated and large-team forms
        who = solve(cost[None], live[None])[0]
        assert set(who.tolist()) <= set(cols), solve
        assert balanced([int((who == e).sum()) for e in cols], n, len(cols)), solve
        assert sum(cost[i, who[i]] for i in range(n)) == pytest.approx(best), solve


@settings(max_examples=80, deadline=None)
@given(st.integers(1, 5), st.integers(0, 5), st.data())
def test_stage_two_covers_the_most_dangerous_corners_at_least_cost(n, corners, data):
    times = np.array(data.draw(st.lists(st.lists(st.sampled_from([0.0, 0.3, 1.0, 4.0, math.inf]),
                                                 min_size=corners, max_size=corners),
                                        min_size=n, max_size=n))).reshape(n, corners)
    group = np.array(data.draw(st.lists(st.booleans(), min_size=n, max_size=n)))
    with_unseen = data.draw(st.booleans())
    arrival = np.array(data.draw(st.lists(st.sampled_from([0.5, 2.0, 6.0, math.inf]), min_size=corners,
                                          max_size=corners))) if with_unseen else None
    dist = np.array(data.draw(st.lists(st.sampled_from([1.0, 3.0, 8.0]), min_size=n, max_size=n)))
    got, lead, chase = team_solve.assign_corners(times[None], group[None], None if arrival is None else arrival[None],
                                                 dist[None])
    got, lead, chase = got[0], lead[0], chase[0]
    members = [i for i in range(n) if group[i]]
    k = len(members)
    sub = times[members]
    games = [c for c in range(corners) if (sub[:, c] > 0).any()]
    unseen = [] if arrival is None else [c for c in range(corners) if c not in games and np.isfinite(arrival[c])]

    def danger_of(c):
        return sub[:, c].max() if c in games else arrival[c]

    danger = sorted(games + unseen, key=lambda c: (danger_of(c), c))[:k]
    assert (got[~group] == -1).all() and not lead[~group].any() and not chase[~group].any()
    assert sorted(int(c) for c in got if c >= 0) == sorted(danger)     # each dangerous corner exactly once
    assert (got[group] == -1).sum() == k - len(danger)
    assert [bool(ch) for ch in chase[group]] == [bool(c >= 0 and c in unseen) for c in got[group]]
    first_game = [c for c in danger if c in games]
    want = int(np.flatnonzero(got == first_game[0])[0]) if first_game else (members[0] if members else None)
    assert np.flatnonzero(lead).tolist() == ([] if want is None else [want])

    def cost(i, c):
        if c in unseen:
            return UNSEEN + NEAR * dist[i]
        t = times[i, c]
        return NO_GAME if t == 0 else 1.0 / t

    best = min((sum(cost(i, c) for i, c in zip(rows, perm, strict=True))
                for rows in itertools.combinations(members, len(danger))
                for perm in itertools.permutations(danger)), default=0.0)
    assert sum(cost(i, c) for i, c in enumerate(got) if c >= 0) == pytest.approx(best)


def test_one_evader_pursuers_cover_different_corners():
    for state in random_states("pillars", 3, 1, 10):
        a = assign(state)
        covered = [c for c in a.corner.values() if c >= 0]
        assert len(covered) == len(set(covered))
