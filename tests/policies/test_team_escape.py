"""The vectorised escape move (`vistrack.policies.batch.team_escape`) equals the scalar
`evaders.escape_action` / `around_heading` row by row, bit for bit, and team-split played on the
batch equals team-split played in the scalar env, episode for episode."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vistrack.envs.maps import load_map
from vistrack.policies.base import heading_to_action
from vistrack.policies.batch.team_escape import around_headings, escape_moves, to_local, vec_to_world
from vistrack.policies.evaders import around_heading, escape_action
from vistrack.policies.map_corners import MapCorners
from vistrack.policies.play import play


def cases(map_name: str, count: int, seed: int):
    """Random corners, positions around them (near and far, on the vertex, on the edges' lines),
    times (tiny, ordinary, beyond the race, inf) and tangent flags."""
    mc = MapCorners.of(load_map(map_name))
    rng = np.random.default_rng(seed)
    corner = rng.integers(len(mc.vertices), size=count)
    v = mc.vertices[corner]
    e = v + rng.normal(scale=rng.choice([0.05, 1.0, 4.0], size=(count, 1)), size=(count, 2))
    p = v + rng.normal(scale=3.0, size=(count, 2))
    e[:5] = v[:5]                                                  # on the vertex
    e[5:10] = v[5:10] + 0.7 * (mc.prev[corner[5:10]] - v[5:10])    # on an edge
    p[10:15] = v[10:15] + 0.3 * (mc.next[corner[10:15]] - v[10:15])
    time = rng.choice([1e-13, 0.3, 1.5, 8.0, math.inf], size=count) * rng.uniform(0.5, 1.5, size=count)
    tangent = rng.random(count) < 0.6
    tangent &= np.isfinite(time)
    return mc, corner, time, tangent, p, e


@pytest.mark.parametrize("map_name", ["pillars", "office", "corner"])
def test_escape_moves_equal_the_scalar_escape_action(map_name):
    mc, corner, time, tangent, p, e = cases(map_name, 400, 7)
    for v_e, clearance in ((0.8, 0.15), (1.7, 0.05)):
        got = escape_moves(mc, corner, time, tangent, p, e, v_e, clearance)
        assert got.dtype == np.float32 and got.shape == (len(corner), 2)
        for w in range(len(corner)):
            want = escape_action([mc.corners[corner[w]]], np.array([time[w]]), np.array([tangent[w]]), p[w], e[w],
                                 v_e, clearance)
            np.testing.assert_array_equal(got[w], want, err_msg=f"{map_name} row {w}, tangent {tangent[w]}")
        assert tangent.sum() > 100 and (~tangent).sum() > 100


def test_frames_and_around_headings_equal_the_corners_own():
    mc, corner, _, _, p, e = cases("pillars", 300, 3)
    loc = to_local(mc, p, corner)[:, 0]
    for w in range(len(corner)):
        c = mc.corners[corner[w]]
        np.testing.assert_array_equal(loc[w], c.to_local(p[w]))
        np.testing.assert_array_equal(vec_to_world(mc, loc[w:w + 1], corner[w:w + 1])[0], c.vec_to_world(loc[w]))
    got = around_headings(mc, corner, p, e, 0.15)
    for w in range(len(corner)):
        np.testing.assert_array_equal(heading_to_action(got[w]),
                                      heading_to_action(around_heading(mc.corners[corner[w]], p[w], e[w], 0.15)))


@pytest.mark.parametrize("setting,pursuer,seeds", [((2, 1), "field-time", [0, 3, 5, 29, 36]),
                                                   ((3, 2), "team-field-time", [0, 13, 25, 27])])
def test_team_split_on_the_batch_plays_as_in_the_scalar_env(setting, pursuer, seeds, monkeypatch):
    """Whole episodes, world by world, against `play`: every agent's position at every step until
    the world's episode ends (to 1e-9 m: the engines' motion agrees to that, not to the bit), every
    evader's tracked time and escape. The seeds include starts where team-split takes the tangent
    branch (about 2% of its moves; counted, so the test cannot lose it)."""
    import vistrack.policies.batch.team_evaders as batch_team_evaders
    from vistrack.envs import BatchTrackingEnv
    from vistrack.policies import make_batch

    n, m = setting
    env_kwargs = {"map": "pillars", "n_pursuers": n, "n_evaders": m, "max_cycles": 160}
    lineup = {**{f"pursuer_{i}": pursuer for i in range(n)}, **{f"evader_{k}": "team-split" for k in range(m)}}
    branches = {"tangent": 0, "around": 0}

    def counted(mc, corner, time, tangent, *rest):
        branches["tangent"] += int(np.sum(tangent))
        branches["around"] += int(np.sum(~tangent))
        return escape_moves(mc, corner, time, tangent, *rest)

    monkeypatch.setattr(batch_team_evaders, "escape_moves", counted)
    scalar = list(play(lineup, seeds, env_kwargs=env_kwargs, record=True))
    env = BatchTrackingEnv(len(seeds), autoreset=False, **env_kwargs)
    obs, _ = env.reset(seed=seeds)
    pols = {a: make_batch(name, a) for a, name in lineup.items()}
    for p in pols.values():
        p.reset(seed=seeds)
    assert pols["evader_0"].vectorised
    steps = np.zeros((len(seeds), m), dtype=np.int64)
    agents = list(lineup)
    path = [env.world_state().positions.copy()]
    while not env.done.all():
        state = env.world_state()
        obs, rew = env.step({a: p.act(obs[a], state) for a, p in pols.items()})[:2]
        for k in range(m):
            steps[:, k] += rew[f"evader_{k}"] < 0
        path.append(env.world_state().positions.copy())
    escaped = env.world_state().escaped
    dt = env.config.dt
    path = np.stack(path)                                            # (T + 1, B, A, 2)
    for w, r in enumerate(scalar):
        for a in agents:
            traj = np.asarray(r.trajectory[a])
            np.testing.assert_allclose(path[:len(traj), w, env.possible_agents.index(a)], traj, rtol=0, atol=1e-9,
                                       err_msg=f"seed {seeds[w]}, {a}")
        times = r.evader_times or {"evader_0": r.tracking_time}
        gone = r.escaped or {"evader_0": r.winner == "evader"}
        for k in range(m):
            assert round(times[f"evader_{k}"] / dt) == steps[w, k], (seeds[w], k)
            assert gone[f"evader_{k}"] == escaped[w, k], (seeds[w], k)
    assert escaped.any() and not escaped.all(), "both outcomes should occur"
    assert branches["tangent"] >= 5 and branches["around"] >= 100, branches
