"""The batched env on the spatial index is the scalar env on the brute force, bit for bit.

The batch runs with every index on (`index_mode("grid")`, or "auto" on big maps, where its
thresholds switch them on); the scalar reference runs the brute-force paths (`index_mode("brute")`:
numpy over every edge, every ray-segment pair and every corner, pymunk's broad phase), so the two
share no query code. Checked every step in every world: positions and velocities bit for bit,
line-of-sight flags, rewards, terminations and truncations exactly, and the observations exactly
(the scan's per-pair arithmetic and the corner ranking are the same in both), also at each
episode end and for the next start. Maps up to 500 obstacles (3,111 vertices).
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from tests.envs.exact_sight import sees as reference_sees
from tests.envs.test_batch_differential import MODES, grazing_starts, scripted_actions
from tests.envs.test_world import thin_walls_map
from vistrack.envs import spatial
from vistrack.envs.batch import BatchTrackingEnv
from vistrack.envs.batch.sight import BATCH_INDEX_MIN as BATCH_SIGHT_MIN
from vistrack.envs.maps import corner_map, load_map, random_map
from vistrack.envs.tracking import TrackingEnv

BIG = ("random-3-500", "random-2-50")


@functools.cache
def tmap(name: str):
    if name.startswith("random"):
        _, seed, n = name.split("-")
        return random_map(int(seed), int(n))
    return {"pillars": load_map("pillars"), "office": load_map("office"), "thin": thin_walls_map(),
            "corner-30": corner_map(math.radians(30))}[name]


def run(name: str, batch_mode: str, seed: int, b: int, steps: int, modes: list[str], graze: bool,
        max_cycles: int, n_pursuers: int = 1) -> dict[str, int]:
    m = tmap(name)
    kwargs = dict(map=m, n_pursuers=n_pursuers, v_e=1.5, max_cycles=max_cycles, n_rays=16)
    with spatial.index_mode(batch_mode):
        batch = BatchTrackingEnv(b, **kwargs)
    with spatial.index_mode("brute"):
        scalars = [TrackingEnv(**kwargs) for _ in range(b)]
    assert not scalars[0].map.occluders.index and scalars[0]._observer._rays.index is False
    agents = batch.possible_agents
    rng = np.random.default_rng(seed)
    options = grazing_starts(scalars[0], rng) if graze else None
    obs, _ = batch.reset(seed=seed, options=options and {k: np.array(v) for k, v in options.items()})
    for i, env in enumerate(scalars):
        so, _ = env.reset(seed=seed + i, options=options)
        for a in agents:
            np.testing.assert_array_equal(obs[a][i], so[a], err_msg=f"reset, world {i}, {a}")
    ends = 0
    for t in range(steps):
        pos = batch.world_state().positions
        acts = {a: np.array([scripted_actions(modes[(k + t // 20) % len(modes)], pos[i], k, m, rng)
                             for i in range(b)], dtype=np.float32) for k, a in enumerate(agents)}
        out = batch.step(acts)
        state = batch.world_state()
        for i, env in enumerate(scalars):
            so, sr, sterm, strunc, si = env.step({a: acts[a][i] for a in agents})
            ended = not env.agents
            ws = env.world_state()
            where = f"{name}, world {i}, step {t}"
            for k, a in enumerate(agents):
                assert out[1][a][i] == sr[a] and out[2][a][i] == sterm[a] and out[3][a][i] == strunc[a], where
                assert out[4][a]["visible"][i] == si[a]["visible"], where
                got = out[4][a]["final_obs"][i] if ended else out[0][a][i]
                np.testing.assert_array_equal(got, so[a], err_msg=where)
                if ended:
                    np.testing.assert_array_equal(out[4][a]["final_positions"][i, k], ws.positions[a])
                else:
                    np.testing.assert_array_equal(state.positions[i, k], ws.positions[a], err_msg=where)
                    np.testing.assert_array_equal(state.velocities[i, k], ws.velocities[a], err_msg=where)
            if ended:
                ends += 1
                so, _ = env.reset()
                for a in agents:
                    np.testing.assert_array_equal(out[0][a][i], so[a], err_msg=f"auto-reset, {where}")
        if t % 10 == 0:  # shapely, independently of both envs
            for i in range(b):
                assert state.los[i, 0, n_pursuers] == reference_sees(state.positions[i, 0],
                                                                   state.positions[i, n_pursuers], m.obstacles)
    return {"ends": ends, "exact_rows": batch._sight.exact_rows}


@settings(max_examples=14, deadline=None, suppress_health_check=[HealthCheck.too_slow],
          phases=[Phase.explicit, Phase.reuse, Phase.generate])
@given(name=st.sampled_from(BIG + ("pillars", "office", "thin", "corner-30")),
       seed=st.integers(0, 10_000), b=st.integers(1, 4), steps=st.integers(5, 50),
       modes=st.lists(st.sampled_from(MODES), min_size=1, max_size=3), graze=st.booleans(),
       max_cycles=st.sampled_from([12, 40, 600]), n_pursuers=st.integers(1, 2),
       batch_mode=st.sampled_from(["grid", "grid", "brute"]))
def test_indexed_batch_is_the_brute_force_scalar_env(name, seed, b, steps, modes, graze, max_cycles,
                                                     n_pursuers, batch_mode):
    """(batch_mode "brute": the batch's own brute-force kernels, which also equal the scalar env
    exactly, observations included.)"""
    run(name, batch_mode, seed, b, steps, modes, graze, max_cycles, n_pursuers)


@pytest.mark.parametrize("name", BIG)
def test_auto_mode_indexes_big_maps_and_stays_exact(name):
    with spatial.index_mode("auto"):
        env = BatchTrackingEnv(2, map=tmap(name))
    assert env._sight.index == (env.map.occluders.n_edges >= BATCH_SIGHT_MIN)
    assert env._observer.ray_index and env._observer.corner_index and env._motion.index
    got = run(name, "auto", 11, 3, 80 if name == "random-3-500" else 120, ["still", "vertex", "edge", "uniform"],
              False, 40)
    assert got["ends"] > 0


def test_compiled_streams_equal_their_numpy_form():
    """Start placement draws through the compiled PCG64 step; it must equal the array form (and
    so numpy's Generator, `test_batch_env.test_streams_are_numpys_pcg64`) draw for draw."""
    from vistrack.envs.batch.rng import PCG64Streams

    a, b = PCG64Streams(list(range(40))), PCG64Streams(list(range(40)))
    rng = np.random.default_rng(1)
    for _ in range(300):
        rows = np.unique(rng.integers(0, 40, rng.integers(1, 30)))
        k = int(rng.integers(1, 4))
        lo, hi = rng.uniform(-5, 0, k), rng.uniform(1, 5, k)
        np.testing.assert_array_equal(a.uniform(rows, lo, hi), b.uniform_numpy(rows, lo, hi))
    np.testing.assert_array_equal(a.hi, b.hi)
    np.testing.assert_array_equal(a.lo, b.lo)


def test_indexed_envs_pickle_and_continue_identically():
    import pickle

    m = tmap("random-3-500")
    batch, scalar = BatchTrackingEnv(3, map=m), TrackingEnv(map=m)
    batch.reset(seed=4)
    scalar.reset(seed=4)
    b2, s2 = pickle.loads(pickle.dumps(batch)), pickle.loads(pickle.dumps(scalar))
    assert b2._observer.ray_index and s2.map.occluders.index and s2.map.occluders._grids is not None
    rng = np.random.default_rng(0)
    for _ in range(30):
        acts = {a: rng.uniform(-1, 1, (3, 2)) for a in batch.possible_agents}
        for x, y in zip(batch.step(acts), b2.step(acts), strict=True):
            for a in x:
                if isinstance(x[a], dict):
                    continue
                np.testing.assert_array_equal(x[a], y[a])
        if scalar.agents:
            one = {a: acts[a][0] for a in scalar.agents}
            assert np.array_equal(scalar.step(one)[0]["evader_0"], s2.step(one)[0]["evader_0"])
