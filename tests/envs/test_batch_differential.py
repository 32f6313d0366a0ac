"""The batched env is the scalar env, world by world (differential property tests, hypothesis).

Reference: `TrackingEnv`, one per world, seeded seed + i (the batch's per-world streams), reset
again after each episode end, stepped with the same actions. Checked every step in every world:
positions and velocities to 1e-9 m (they are in fact bit-identical), line-of-sight flags,
rewards, terminations and truncations exactly, observations to 1e-5, and at each episode end the
final observation and the next start. Independently of both envs, shapely checks that no agent
disc overlaps an obstacle and that the LOS flags are right.

Maps: every built-in (corner at several wedge angles, pillars, office, random with several
seeds), a concave map with 1 cm walls, a 2-degree spike and a narrow slot. Actions: uniform
(beyond the unit disc too), full speed at the nearest obstacle vertex (pressing into corners,
grazing vertices), full speed along and into the nearest edge (sliding, max speed into an edge),
standing still, chasing / fleeing the other agent; starts from the streams or placed on a sight
line through a vertex (grazing).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st
from shapely.geometry import Polygon

from tests.envs.exact_sight import sees as reference_sees
from tests.envs.test_world import thin_walls_map
from vistrack.envs.batch import BatchTrackingEnv
from vistrack.envs.maps import corner_map, load_map, random_map
from vistrack.envs.tracking import TrackingEnv
from vistrack.envs.visibility import line_of_sight

MAPS = {"corner": corner_map(), "corner-30": corner_map(math.radians(30)),
        "corner-150": corner_map(math.radians(150)), "pillars": load_map("pillars"),
        "office": load_map("office"), "thin": thin_walls_map(),
        **{f"random-{k}": random_map(k) for k in (0, 1, 2, 5)}}
MODES = ("uniform", "vertex", "edge", "still", "chase", "flee")


def edge_push(p: np.ndarray, tmap) -> np.ndarray:
    """Full speed along the nearest obstacle edge, tilted 20 degrees into it."""
    best, out = np.inf, np.array([1.0, 0.0])
    for poly in tmap.obstacles:
        for k in range(len(poly)):
            a, b = poly[k], poly[(k + 1) % len(poly)]
            e = b - a
            t = np.clip(np.dot(p - a, e) / np.dot(e, e), 0.0, 1.0)
            d = np.linalg.norm(p - (a + t * e))
            if d < best:
                u = e / np.linalg.norm(e)
                inward = np.array([u[1], -u[0]])          # CCW polygon: right of the edge is inside
                best, out = d, math.cos(0.35) * u + math.sin(0.35) * inward
    return out


def scripted_actions(mode: str, pos: np.ndarray, k: int, tmap, rng: np.random.Generator) -> np.ndarray:
    """(2,) action of agent k for one world's positions (A, 2)."""
    p = pos[k]
    if mode == "uniform":
        return rng.uniform(-1.5, 1.5, 2)
    if mode == "still":
        return np.zeros(2)
    if mode == "edge":
        return edge_push(p, tmap) * 1.2
    if mode in ("chase", "flee"):
        d = pos[(k + 1) % len(pos)] - p
        d = d / max(float(np.linalg.norm(d)), 1e-12)
        return d if mode == "chase" else -d
    verts = np.concatenate(tmap.obstacles)
    d = verts[np.argmin(((verts - p) ** 2).sum(1))] - p
    return d / max(float(np.linalg.norm(d)), 1e-12) * 3.0


def grazing_starts(env: TrackingEnv, rng: np.random.Generator) -> dict[str, tuple[float, float]] | None:
    """Pursuer and evader on one sight line through an obstacle vertex (exactly, in floats:
    e = v + (v - p) with p on a 1/8 m grid), if such free positions are found."""
    verts = np.concatenate(env.map.obstacles)
    for _ in range(200):
        v = verts[rng.integers(len(verts))]
        p = np.round(rng.uniform(*np.reshape(env._world.box, (2, 2)), 2) * 8) / 8
        e = v + (v - p)
        if env._world.is_free(*p) and env._world.is_free(*e) and line_of_sight(p, e, env.map):
            return {"pursuer": tuple(p), "evader": tuple(e)}
    return None


def shapely_clearance(tmap, pts: np.ndarray) -> np.ndarray:
    geoms = shapely.points(pts)
    d = np.full(len(pts), np.inf)
    for poly in tmap.obstacles:
        shape = Polygon(poly)
        dist = shapely.distance(geoms, shape)
        dist[shapely.contains(shape, geoms)] = -1.0
        d = np.minimum(d, dist)
    return d


def assert_same_step(i, t, scalar_out, batch_out, agents):
    """World i of a batch step equals the scalar env's step (obs: the final one at an end)."""
    so, sr, st_, su, si = scalar_out
    obs, rew, term, trunc, info = batch_out
    for a in agents:
        where = f"world {i}, step {t}, {a}"
        assert rew[a][i] == sr[a], where
        assert term[a][i] == st_[a] and trunc[a][i] == su[a], where
        assert info[a]["visible"][i] == si[a]["visible"], where
        assert info[a]["time"][i] == si[a]["time"], where
        got = info[a]["final_obs"][i] if (st_[a] or su[a]) else obs[a][i]
        np.testing.assert_allclose(got, so[a], atol=1e-5, rtol=0, err_msg=where)
        if st_[a]:
            np.testing.assert_array_equal(info[a]["broke_at"][i], si[a]["broke_at"], err_msg=where)


def run_differential(map_name, n_pursuers, speeds, dt, radius, seed, b, steps, modes, graze,
                     max_cycles) -> dict[str, int]:
    """Runs both envs side by side (see the module docstring); returns counts of what happened."""
    tmap = MAPS[map_name]
    kwargs = dict(map=tmap, n_pursuers=n_pursuers, v_p=speeds[0], v_e=speeds[1], dt=dt, radius=radius,
                  max_cycles=max_cycles, n_rays=8)
    batch = BatchTrackingEnv(b, **kwargs)
    scalars = [TrackingEnv(**kwargs) for _ in range(b)]
    agents = batch.possible_agents
    rng = np.random.default_rng(seed)
    options = grazing_starts(scalars[0], rng) if graze else None
    obs, _ = batch.reset(seed=seed, options=options and {k: np.array(v) for k, v in options.items()})
    for i, env in enumerate(scalars):
        so, _ = env.reset(seed=seed + i, options=options)
        for a in agents:
            np.testing.assert_array_equal(obs[a][i], so[a], err_msg=f"reset, world {i}, {a}")
    track, flags = [], []
    seen_ends = {"terminated": 0, "truncated": 0}
    for t in range(steps):
        pos = batch.world_state().positions
        acts = {a: np.array([scripted_actions(modes[(k + t // 25) % len(modes)], pos[i], k, tmap, rng)
                             for i in range(b)], dtype=np.float32) for k, a in enumerate(agents)}
        out = batch.step(acts)
        seen_ends["terminated"] += int(out[2][agents[0]].sum())
        seen_ends["truncated"] += int(out[3][agents[0]].sum())
        state = batch.world_state()
        for i, env in enumerate(scalars):
            ref = env.step({a: acts[a][i] for a in agents})
            assert_same_step(i, t, ref, out, agents)
            ended = not env.agents
            ws = env.world_state()
            for k, a in enumerate(agents):
                if ended:
                    np.testing.assert_array_equal(out[4][a]["final_positions"][i, k], ws.positions[a])
                else:
                    assert np.abs(state.positions[i, k] - ws.positions[a]).max() <= 1e-9
                    assert np.abs(state.velocities[i, k] - ws.velocities[a]).max() <= 1e-9
            if ended:
                so, _ = env.reset()
                for a in agents:
                    np.testing.assert_array_equal(out[0][a][i], so[a], err_msg=f"auto-reset world {i}")
                    np.testing.assert_array_equal(state.positions[i, agents.index(a)],
                                                  env.world_state().positions[a])
        track.append(state.positions.reshape(-1, 2))
        flags.append((state.positions[:, 0].copy(), state.positions[:, n_pursuers].copy(),
                      state.los[:, 0, n_pursuers].copy()))
    pts = np.concatenate(track)
    assert shapely_clearance(tmap, pts).min() >= radius - 1e-9
    for p, e, seen in flags[:: max(1, len(flags) // 10)]:
        for i in range(b):
            assert seen[i] == reference_sees(p[i], e[i], tmap.obstacles)
    return {**seen_ends, "exact_rows": batch._sight.exact_rows}


# no shrinking: a failure prints its (already small) example; shrinking these runs takes minutes
@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow],
          phases=[Phase.explicit, Phase.reuse, Phase.generate])
@given(map_name=st.sampled_from(sorted(MAPS)), n_pursuers=st.integers(1, 2),
       speeds=st.sampled_from([(1.0, 0.8), (3.0, 3.0), (0.5, 6.0)]),
       dt=st.sampled_from([0.05, 0.1, 0.2]), radius=st.sampled_from([0.1, 0.3]),
       seed=st.integers(0, 10_000), b=st.integers(1, 5), steps=st.integers(5, 60),
       modes=st.lists(st.sampled_from(MODES), min_size=1, max_size=3), graze=st.booleans(),
       max_cycles=st.sampled_from([15, 40, 600]))
def test_batch_matches_scalar(map_name, n_pursuers, speeds, dt, radius, seed, b, steps, modes, graze,
                              max_cycles):
    run_differential(map_name, n_pursuers, speeds, dt, radius, seed, b, steps, modes, graze, max_cycles)


@pytest.mark.parametrize("map_name", sorted(MAPS))
def test_every_map_long_run(map_name):
    """Every map, many episodes per world (auto-resets): the pursuer mostly stands, the evader
    runs at vertices and along edges, so sight breaks and episodes end both ways."""
    got = run_differential(map_name, 1, (0.3, 2.0), 0.05, 0.1, 7, 6, 200, ("still", "vertex", "edge", "uniform"),
                           False, 60)
    assert got["truncated"] > 0
    if map_name in ("pillars", "office") or map_name.startswith("random"):
        assert got["terminated"] > 0  # (corner: see test_sight_through_a_vertex_exactly)


def test_sight_through_a_vertex_exactly():
    """Corner map, pursuer at (-3, -3): the evader walks down x = 3 in exact steps of 1/8 m, sees
    the pursuer exactly through the vertex at y = 3 (touching does not block) and is hidden one
    step later; the batch decides the grazing step by its exact fallback, as the scalar env."""
    kwargs = dict(map="corner", v_e=1.0, dt=0.125, n_rays=4)
    start = {"pursuer": (-3.0, -3.0), "evader": (3.0, 3.5)}
    scalar = TrackingEnv(**kwargs)
    scalar.reset(options=start)
    batch = BatchTrackingEnv(3, **kwargs)
    batch.reset(options={k: np.array(v) for k, v in start.items()})
    down = {"pursuer_0": np.zeros(2), "evader_0": np.array([0.0, -1.0])}
    for t in range(1, 6):
        ref = scalar.step(down)
        out = batch.step({a: np.tile(v, (3, 1)) for a, v in down.items()})
        for i in range(3):
            assert_same_step(i, t, ref, out, batch.possible_agents)
        assert bool(out[2]["evader_0"][0]) == (t == 5)
    assert batch._sight.exact_rows >= 3  # the step on the sight line through the vertex
