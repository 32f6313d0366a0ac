"""The batched team game (n pursuers x m evaders) is the scalar team env, world by world.

Reference: `TrackingEnv(n_pursuers=n, n_evaders=m)`, one per world, seeded seed + i, reset after
each episode end, stepped with the same actions (an evader that has left gets none in the scalar
env; the batch gets a junk one, NaN included, which it must ignore). Checked every step in every
world: positions and velocities to 1e-9 m, each pair's sight (`world(i).sees`, `visible`,
`escaped`) exactly, rewards, terminations, truncations, "visible", "winner", "tracked_times" and
"escaped" exactly, "broke_at" where the scalar env has one, observations to 1e-5 (the final ones
at an end), and the next start after an auto-reset. Independently of both envs, the evaders that
leave are re-derived from an exact rational sight test (`tests/envs/exact_sight.py`).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from tests.envs.exact_sight import sees as reference_sees
from tests.envs.test_batch_differential import MAPS, MODES, scripted_actions
from vistrack.envs.batch import BatchTrackingEnv
from vistrack.envs.tracking import TrackingEnv

TEAM_MAPS = ("pillars", "office", "corner", "random-1", "thin")


def check_world(i, t, ref, out, scalar: TrackingEnv, state, before: list[str]) -> None:
    """World i of the batch step `out` equals the scalar step `ref` (see the module docstring)."""
    so, sr, st_, su, si = ref
    obs, rew, term, trunc, info = out
    ended = not scalar.agents
    for a in before:
        where = f"world {i}, step {t}, {a}"
        assert rew[a][i] == sr[a], where
        assert term[a][i] == st_[a] and trunc[a][i] == su[a], where
        for key in ("visible", "time", "winner"):
            assert info[a][key][i] == si[a][key], (where, key)
        np.testing.assert_array_equal(info[a]["tracked_times"][i], si[a]["tracked_times"], err_msg=where)
        np.testing.assert_array_equal(info[a]["escaped"][i], si[a]["escaped"], err_msg=where)
        broke = info[a]["broke_at"][i]
        if np.isfinite(broke).all():
            np.testing.assert_array_equal(broke, si[a]["broke_at"], err_msg=where)
        else:
            assert not si[a]["broke_at"].any(), where
        got = info[a]["final_obs"][i] if ended and "final_obs" in info[a] else obs[a][i]
        np.testing.assert_allclose(got, so[a], atol=1e-5, rtol=0, err_msg=where)
    for a in set(scalar.possible_agents) - set(before):   # left earlier: stays terminated, reward 0
        assert term[a][i] and not trunc[a][i] and rew[a][i] == 0.0, (i, t, a)
    if not ended:
        ws, bs = scalar.world_state(), state.world(i)
        assert ws.sees == bs.sees and ws.visible == bs.visible and ws.escaped == bs.escaped, (i, t)
        for a in scalar.possible_agents:
            assert np.abs(ws.positions[a] - bs.positions[a]).max() <= 1e-9, (i, t, a)
            assert np.abs(ws.velocities[a] - bs.velocities[a]).max() <= 1e-9, (i, t, a)


def run_team_differential(map_name, n, m, speeds, dt, seed, b, steps, modes, max_cycles, reward="zero_sum",
                          still_pursuers=False):
    tmap = MAPS[map_name]
    kwargs = dict(map=tmap, n_pursuers=n, n_evaders=m, v_p=speeds[0], v_e=speeds[1], dt=dt,
                  max_cycles=max_cycles, n_rays=8, reward=reward)
    batch = BatchTrackingEnv(b, **kwargs)
    scalars = [TrackingEnv(**kwargs) for _ in range(b)]
    agents = batch.possible_agents
    rng = np.random.default_rng(seed)
    obs, infos = batch.reset(seed=seed)
    for i, env in enumerate(scalars):
        so, si = env.reset(seed=seed + i)
        for a in agents:
            np.testing.assert_array_equal(obs[a][i], so[a], err_msg=f"reset, world {i}, {a}")
            np.testing.assert_array_equal(infos[a]["tracked_times"][i], si[a]["tracked_times"])
    counts = {"left": 0, "all_left": 0, "truncated": 0}
    for t in range(steps):
        state = batch.world_state()
        pos = state.positions
        acts = {a: np.array([scripted_actions("still" if still_pursuers and k < n else
                                              modes[(k + t // 20) % len(modes)], pos[i], k, tmap, rng)
                             for i in range(b)], dtype=np.float32) for k, a in enumerate(agents)}
        escaped = state.escaped
        for j in range(m):  # junk for evaders that left: the batch must ignore it
            acts[agents[n + j]][escaped[:, j]] = np.nan
        befores = [list(env.agents) for env in scalars]
        out = batch.step(acts)
        after = batch.world_state()
        for i, env in enumerate(scalars):
            ref = env.step({a: acts[a][i] for a in befores[i]})
            check_world(i, t, ref, out, env, after, befores[i])
            counts["left"] += sum(bool(ref[2][a]) for a in befores[i] if a.startswith("evader"))
            if not env.agents:
                counts["all_left" if ref[2][agents[0]] else "truncated"] += 1
                so, _ = env.reset()
                for a in agents:
                    np.testing.assert_array_equal(out[0][a][i], so[a], err_msg=f"auto-reset world {i}")
            else:  # the evaders that left: re-derived with the exact rational sight test
                ws = env.world_state()
                for e in ws.evaders:
                    assert any(reference_sees(ws.positions[p], ws.positions[e], tmap.obstacles)
                               for p in ws.pursuers), (i, t, e)
    return counts


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow],
          phases=[Phase.explicit, Phase.reuse, Phase.generate])
@given(map_name=st.sampled_from(TEAM_MAPS), n=st.integers(1, 3), m=st.integers(2, 3),
       speeds=st.sampled_from([(1.0, 0.8), (0.4, 2.0), (0.5, 6.0)]), dt=st.sampled_from([0.05, 0.2]),
       seed=st.integers(0, 10_000), b=st.integers(1, 4), steps=st.integers(5, 50),
       modes=st.lists(st.sampled_from(MODES), min_size=1, max_size=3),
       max_cycles=st.sampled_from([12, 40, 600]), reward=st.sampled_from(["zero_sum", "sparse"]))
def test_batch_team_matches_scalar(map_name, n, m, speeds, dt, seed, b, steps, modes, max_cycles, reward):
    run_team_differential(map_name, n, m, speeds, dt, seed, b, steps, modes, max_cycles, reward)


@pytest.mark.parametrize("map_name,n,m", [("pillars", 2, 2), ("office", 1, 2), ("random-2", 3, 2), ("pillars", 1, 3)])
def test_team_long_run_sees_every_ending(map_name, n, m):
    """Many episodes per world: evaders leave one by one, episodes end with every evader gone
    and at the step limit, all as in the scalar env."""
    got = run_team_differential(map_name, n, m, (0.3, 3.0), 0.1, 11, 4, 200, ("uniform", "flee", "edge"), 80,
                                still_pursuers=True)
    assert got["left"] >= 2 and got["all_left"] >= 1 and got["truncated"] >= 1, got


def test_team_batch_without_autoreset_freezes_and_callable_rewards():
    """autoreset=False: a finished world repeats its final flags; a callable reward sees the team
    state (escaped evaders) and evaders that left get 0."""
    def reward(state, terminated, truncated):
        return {a: float(len(state.escaped)) for a in state.positions}

    kwargs = dict(map="pillars", n_pursuers=1, n_evaders=2, v_p=0.3, v_e=2.0, max_cycles=30, reward=reward)
    batch = BatchTrackingEnv(3, autoreset=False, **kwargs)
    scalars = [TrackingEnv(**kwargs) for _ in range(3)]
    batch.reset(seed=5)
    for i, env in enumerate(scalars):
        env.reset(seed=5 + i)
    flee = {a: np.tile([1.0, 0.3], (3, 1)) for a in batch.possible_agents}
    for t in range(40):
        befores = [list(env.agents) for env in scalars]
        out = batch.step(flee)
        for i, env in enumerate(scalars):
            if befores[i]:
                ref = env.step({a: flee[a][i] for a in befores[i]})
                check_world(i, t, ref, out, env, batch.world_state(), befores[i])
            else:
                assert out[2]["pursuer_0"][i] or out[3]["pursuer_0"][i]
                assert all(out[1][a][i] == 0.0 for a in batch.possible_agents)
    assert batch.world_state().done.all()


def test_per_world_horizons_in_the_team_game():
    """reset(options={"max_cycles": (B,)}) in a team batch: world i truncates (and observes its
    elapsed fraction) as TrackingEnv(max_cycles=m[i]) with the same team rules."""
    horizons = np.array([5, 9, 14])
    kwargs = dict(map="office", n_pursuers=2, n_evaders=2, v_p=0.5, v_e=2.5)
    batch = BatchTrackingEnv(3, autoreset=False, **kwargs)
    batch.reset(seed=4, options={"max_cycles": horizons})
    scalars = [TrackingEnv(max_cycles=int(h), **kwargs) for h in horizons]
    for i, env in enumerate(scalars):
        env.reset(seed=4 + i)
    rng = np.random.default_rng(2)
    for t in range(16):
        acts = {a: rng.uniform(-1, 1, (3, 2)) for a in batch.possible_agents}
        befores = [list(env.agents) for env in scalars]
        out = batch.step(acts)
        for i, env in enumerate(scalars):
            if befores[i]:
                check_world(i, t, env.step({a: acts[a][i] for a in befores[i]}), out, env, batch.world_state(),
                            befores[i])
    assert batch.world_state().done.all()
