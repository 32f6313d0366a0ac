"""Batched team pursuers (`make_batch("team-field-time" | "team-corner")`) equal the scalar ones.

On random team states (random free positions and velocities, random evaders already out of
play, on pillars, office and a random map) every world's batched assignment (evader, corner,
lead of each pursuer) equals the scalar `team.assign` of ``state.world(i)``, and every pursuer's
batched action equals the scalar `TeamPursuer`'s exactly; then whole team episodes are played
batched and scalar side by side with equal actions and positions every step.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tests.policies.batch_helpers import random_state
from vistrack.envs import BatchTrackingEnv
from vistrack.envs.tracking import TrackingEnv
from vistrack.policies import make, make_batch
from vistrack.policies.batch.team_assign import batch_assign
from vistrack.policies.team import assign

SETTINGS = [("pillars", 2, 1), ("office", 3, 2), ("pillars", 3, 2), ("random", 2, 3)]


def team_state(env: BatchTrackingEnv, rng: np.random.Generator):
    """A random snapshot of a team batch with random evaders out of play (never all of them)."""
    state = random_state(env, rng)
    n, m, b = env.config.n_pursuers, env.config.n_evaders, env.num_envs
    escaped = rng.random((b, m)) < 0.3
    escaped[escaped.all(axis=1), 0] = False
    los = state.los.copy()
    for j in range(m):
        los[escaped[:, j], n + j, :] = False
        los[escaped[:, j], :, n + j] = False
    return dataclasses.replace(state, los=los, escaped=escaped)


@pytest.mark.parametrize("map_name,n,m", SETTINGS)
@pytest.mark.parametrize("name", ["team-field-time", "team-corner"])
def test_batched_team_equals_scalar_on_random_states(map_name, n, m, name):
    env = BatchTrackingEnv(24, map=map_name, n_pursuers=n, n_evaders=m)
    obs, _ = env.reset(seed=3)
    rng = np.random.default_rng(n * 10 + m)
    chased = 0
    for _ in range(2):
        state = team_state(env, rng)
        rows = np.arange(env.num_envs)
        got = batch_assign(state, rows)
        pursuers = [make_batch(name, f"pursuer_{i}") for i in range(n)]
        for p in pursuers:
            p.reset(seed=0)
        batched = [p.act(obs[p.agent], state) for p in pursuers]
        assert all(p.vectorised for p in pursuers)
        for w in rows:
            world = state.world(int(w))
            ref = assign(world)
            ids = [f"pursuer_{i}" for i in range(n)]
            assert [state.agents[e] for e in got.evader[w]] == [ref.evader[a] for a in ids], w
            assert got.corner[w].tolist() == [ref.corner[a] for a in ids], w
            assert {ids[i] for i in np.flatnonzero(got.lead[w])} == set(ref.lead.values()), w
            assert {ids[i] for i in np.flatnonzero(got.chase[w])} == set(ref.chase), w
            chased += len(ref.chase)
            for i, a in enumerate(ids):
                scalar = make(name, a)
                scalar.reset(0)
                np.testing.assert_array_equal(batched[i][w], scalar.act(obs[a][w], world), err_msg=f"world {w} {a}")
    assert chased > 0  # some pursuers cover unseen corners (that branch is compared too)


@pytest.mark.parametrize("map_name,n,m,evader", [("pillars", 2, 1, "to-corner"), ("office", 3, 2, "tangent")])
def test_batched_team_plays_the_scalar_episodes(map_name, n, m, evader):
    b, seed, kwargs = 3, 7, dict(map=map_name, n_pursuers=n, n_evaders=m, max_cycles=60)
    benv = BatchTrackingEnv(b, **kwargs)
    bobs, _ = benv.reset(seed=seed)
    agents = benv.possible_agents
    names = {a: ("team-field-time" if a.startswith("pursuer") else evader) for a in agents}
    batch = {a: make_batch(v, a) for a, v in names.items()}
    for p in batch.values():
        p.reset(seed=seed)
    envs = [TrackingEnv(**kwargs) for _ in range(b)]
    sobs = [e.reset(seed=seed + i)[0] for i, e in enumerate(envs)]
    scal = [{a: make(v, a) for a, v in names.items()} for _ in range(b)]
    for i, pols in enumerate(scal):
        for p in pols.values():
            p.reset(seed + i)
    for t in range(60):
        state = benv.world_state()
        acts = {a: p.act(bobs[a], state) for a, p in batch.items()}
        for i, env in enumerate(envs):
            if not env.agents:
                continue
            ws = env.world_state()
            ref = {a: scal[i][a].act(sobs[i][a], ws) for a in env.agents}
            for a in env.agents:
                np.testing.assert_array_equal(acts[a][i], ref[a], err_msg=f"step {t}, world {i}, {a}")
            sobs[i] = env.step(ref)[0]
        bobs, _, term, trunc, _ = benv.step(acts)
        for i, env in enumerate(envs):
            if env.agents:
                ws = env.world_state()
                for k, a in enumerate(agents):
                    assert np.abs(benv.pos[i, k] - ws.positions[a]).max() <= 1e-9
        if all(not e.agents for e in envs):
            break


@pytest.mark.parametrize("name", ["greedy", "keep-distance", "field-time", "field-distance"])
def test_single_pursuers_skip_the_evaders_that_left(name):
    """Independent pursuers in team worlds with evaders out of play: each chases its nearest evader
    still in play, as the scalar policy (whose `WorldState.evaders` leaves the others out)."""
    env = BatchTrackingEnv(24, map="pillars", n_pursuers=2, n_evaders=3)
    obs, _ = env.reset(seed=5)
    state = team_state(env, np.random.default_rng(9))
    assert state.escaped.any()
    pol = make_batch(name, "pursuer_1")
    pol.reset(seed=0)
    got = pol.act(obs["pursuer_1"], state)
    for w in range(env.num_envs):
        scalar = make(name, "pursuer_1")
        scalar.reset(0)
        np.testing.assert_array_equal(got[w], scalar.act(obs["pursuer_1"][w], state.world(w)), err_msg=f"world {w}")


def kept_at_end(pursuer: str, evader: str, seeds: int, n: int = 3, m: int = 2) -> int:
    """Evaders still tracked at the 30 s horizon, summed over pillars n x m episodes of seeds
    0..seeds-1 played as one batch (the starts and play of `scripts/team_goals.py`)."""
    env = BatchTrackingEnv(seeds, autoreset=False, map="pillars", n_pursuers=n, n_evaders=m, max_cycles=600)
    obs, _ = env.reset(seed=list(range(seeds)))
    pols = {a: make_batch(pursuer if a.startswith("pursuer") else evader, a) for a in env.possible_agents}
    for p in pols.values():
        p.reset(seed=list(range(seeds)))
    while not env.done.all():
        state = env.world_state()
        obs = env.step({a: p.act(obs[a], state) for a, p in pols.items()})[0]
    return int((~env.world_state().escaped).sum())


@pytest.mark.slow
def test_coordinated_team_keeps_more_evaders_than_independent_pursuers_in_3x2():
    """Pillars 3 x 2 against to-corner, the 40 starts of seeds 0..39: measured 59 of 80 evaders
    kept by team-field-time, 48 by three independent field-time pursuers (200 starts: 76.2% and
    64.5%, docs/teams.md); the claim, with half that margin: at least 6 more."""
    team = kept_at_end("team-field-time", "to-corner", 40)
    indep = kept_at_end("field-time", "to-corner", 40)
    assert team >= indep + 6, (team, indep)


@pytest.mark.parametrize("map_name", ["pillars", "office"])
def test_solve_local_with_given_sight_equals_its_own_sight_tests(map_name):
    """`solve_local(sees=...)` (the team assignment's sight tests, shared) returns exactly what
    `solve_local` finds with its own tests; a mis-shaped `sees` is refused."""
    from vistrack.policies.fields import solve_local
    from vistrack.policies.map_corners import MapCorners, vertices_visible

    env = BatchTrackingEnv(64, map=map_name)
    env.reset(seed=5)
    state = random_state(env, np.random.default_rng(1))
    mc = MapCorners.of(state.map)
    p, e = state.positions[:, 0], state.positions[:, 1]
    sees = vertices_visible(p, mc) & vertices_visible(e, mc)
    mask = np.random.default_rng(2).random(sees.shape) < 0.8
    for kw in ({}, {"mask": mask}):
        ref = solve_local(mc, p, e, v_p=1.0, v_e=0.8, **kw)
        got = solve_local(mc, p, e, v_p=1.0, v_e=0.8, sees=sees, **kw)
        assert len(ref.point) > 0
        for f in ("point", "corner", "time", "heading", "code"):
            np.testing.assert_array_equal(getattr(got, f), getattr(ref, f))
    with pytest.raises(ValueError, match="sees must have shape"):
        solve_local(mc, p, e, v_p=1.0, v_e=0.8, sees=sees[:, :-1])
