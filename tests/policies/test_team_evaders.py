"""The team-aware evader "team-split" (`vistrack.policies.team_evaders`).

Its cover D[c] is checked against the exact corner solver (`solve_local(exact=True)`, one pursuer
at a time, `solve_grid`), not against the table it reads; its choice is the least-covered corner
it sees; two evaders at the same spot split up; a collapsed pair of pursuers covers exactly what
one of them covers; and in play it escapes a pair of field-time pursuers more often than the
single-pursuer scripts do (tangent, which plays the nearest pursuer only).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from vistrack.envs import BatchTrackingEnv, TrackingEnv
from vistrack.policies import make, make_batch
from vistrack.policies.fields import solve_local
from vistrack.policies.map_corners import MapCorners, vertices_visible
from vistrack.policies.team_evaders import choose_corners, team_cover


def states(map_name: str, n: int, m: int, count: int, seed: int):
    env = TrackingEnv(map=map_name, n_pursuers=n, n_evaders=m)
    for s in range(seed, seed + count):
        env.reset(seed=s)
        yield env.world_state()


@pytest.mark.parametrize("map_name", ["pillars", "office"])
def test_cover_is_the_best_pursuer_of_the_exact_corner_game(map_name):
    checked = 0
    for state in states(map_name, 2, 1, 25, 0):
        mc = MapCorners.of(state.map)
        cover, best, _ = team_cover(state, mc, "evader_0")
        e = state.positions["evader_0"]
        exact = np.zeros((2, len(mc.vertices)))
        for i, a in enumerate(state.pursuers):
            loc = solve_local(mc, state.positions[a][None], e, v_p=1.0, v_e=0.8, exact=True)
            exact[i, loc.corner] = loc.time
        seen = vertices_visible(e[None], mc)[0]
        assert np.array_equal(cover < 0, ~seen)
        for c in np.flatnonzero(seen):
            want = exact[:, c].max()
            if np.isfinite(want) and want > 0:
                assert cover[c] == pytest.approx(want, rel=0.02), (c, cover[c], want)
                checked += 1
            else:
                assert (cover[c] == want) or (want > 30 and cover[c] > 30), (c, cover[c], want)
        c = choose_corners(state, mc, "evader_0")["evader_0"][0]
        assert cover[c] == cover[seen].min()
    assert checked >= 20


def test_collapsed_pursuers_cover_what_one_covers_and_evaders_split():
    for state in states("pillars", 2, 2, 15, 40):
        mc = MapCorners.of(state.map)
        p0 = state.positions["pursuer_0"]
        one = dataclasses.replace(state, positions={**state.positions, "pursuer_1": p0.copy()})
        cover2, _, _ = team_cover(one, mc, "evader_0")
        single = dataclasses.replace(one, positions={k: v for k, v in one.positions.items() if k != "pursuer_1"},
                                     max_speeds={k: v for k, v in one.max_speeds.items() if k != "pursuer_1"})
        cover1, _, _ = team_cover(single, mc, "evader_0")
        np.testing.assert_array_equal(cover2, cover1)
        same = dataclasses.replace(state, positions={**state.positions, "evader_1": state.positions["evader_0"].copy()})
        got = choose_corners(same, mc, "evader_1")
        if (team_cover(same, mc, "evader_0")[0] >= 0).sum() >= 2:
            assert got["evader_0"][0] != got["evader_1"][0]


def test_team_split_beats_tangent_against_two_field_time_pursuers():
    """Pillars 2 x 1, 40 seeded starts, 15 s: team-split escapes more often than tangent
    (measured with 200 episodes / 30 s: 45% vs 19% escapes, docs/teams.md; here a margin of 4 episodes)."""
    b, kwargs = 40, dict(map="pillars", n_pursuers=2, n_evaders=1, max_cycles=300)
    escaped = {}
    for evader in ("team-split", "tangent"):
        env = BatchTrackingEnv(b, autoreset=False, **kwargs)
        obs, _ = env.reset(seed=list(range(b)))
        pols = {a: make_batch("field-time" if a.startswith("pursuer") else evader, a) for a in env.agents}
        while not env.done.all():
            st = env.world_state()
            obs = env.step({a: p.act(obs[a], st) for a, p in pols.items()})[0]
        escaped[evader] = int(env.world_state().escaped.sum())
    assert escaped["team-split"] >= escaped["tangent"] + 4, escaped


def test_registered_and_plays_in_the_scalar_env():
    env = TrackingEnv(map="office", n_pursuers=3, n_evaders=2, max_cycles=40)
    obs, _ = env.reset(seed=2)
    pols = {a: make("team-split" if a.startswith("evader") else "team-field-time", a) for a in env.agents}
    while env.agents:
        st = env.world_state()
        acts = {a: pols[a].act(obs[a], st) for a in env.agents}
        assert all(np.all(np.abs(v) <= 1.0 + 1e-6) for v in acts.values())
        obs = env.step(acts)[0]


@pytest.mark.parametrize("map_name,n,m", [("pillars", 2, 1), ("office", 3, 2), ("random", 2, 3)])
def test_batched_team_split_equals_scalar_on_random_states(map_name, n, m):
    from tests.policies.test_batch_team import team_state

    env = BatchTrackingEnv(24, map=map_name, n_pursuers=n, n_evaders=m)
    obs, _ = env.reset(seed=1)
    state = team_state(env, np.random.default_rng(m))
    for k in range(m):
        agent = f"evader_{k}"
        pol = make_batch("team-split", agent)
        assert pol.vectorised
        pol.reset(seed=0)
        got = pol.act(obs[agent], state)
        for w in range(env.num_envs):
            if state.escaped[w, k]:
                continue
            np.testing.assert_array_equal(got[w], make("team-split", agent).act(obs[agent][w], state.world(w)),
                                          err_msg=f"world {w}, {agent}")
