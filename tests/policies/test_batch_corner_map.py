"""The batched corner pursuer on the corner map is the scalar `CornerPursuer`, world by world.

Its plans are arrays (`vistrack.policies.batch.corner_map`); the reference is the scalar policy
itself, one copy per world, fed the same states (`scalar_actions`) or playing the same episodes in
scalar envs side by side (`play_side_by_side`: actions compared exactly every step, through
auto-resets, with and without the reset mask). States: random ones (every region, hidden evaders),
the running episodes of several evaders, three wedge angles, several speed ratios, a corner map
turned and moved off the solver's frame, and two evaders (the nearer one is played).
"""

from __future__ import annotations

import numpy as np
import pytest

from tests.envs.map_fixtures import moved_corner
from tests.policies.batch_helpers import MAPS, play_side_by_side, random_state, scalar_actions
from vistrack.envs import BatchTrackingEnv
from vistrack.policies import make, make_batch
from vistrack.policies.batch.corner_map import OBJECT, STRAIGHT, straight_realisable

CORNERS = ["corner-30", "corner-90", "corner-150"]


@pytest.mark.parametrize("map_key", CORNERS)
@pytest.mark.parametrize("v_e", [0.5, 0.8, 1.3])
@pytest.mark.parametrize("visible_only", [True, False])
def test_random_states_equal_scalar(map_key: str, v_e: float, visible_only: bool) -> None:
    env = BatchTrackingEnv(96, **MAPS[map_key], v_e=v_e, n_rays=8)
    env.reset(seed=0)
    for seed in range(2):
        state = random_state(env, np.random.default_rng(seed * 7 + int(v_e * 10)), visible_only=visible_only)
        pol = make_batch("corner", "pursuer_0")
        got = pol.act(None, state)
        assert pol.vectorised
        want = scalar_actions("corner", "pursuer_0", [None] * env.num_envs, state, [0] * env.num_envs)
        np.testing.assert_array_equal(got, want)


def follow_sequence(env: BatchTrackingEnv, seed: int, steps: int, options: dict | None = None) -> set[tuple]:
    """One batched policy and one scalar copy per world fed the same consecutive states of a batch
    run (random evader actions; no auto-reset within `steps`); returns the (kind, realisable) pairs
    of the plans seen."""
    b = env.num_envs
    env.reset(seed=seed, options=options)
    pol = make_batch("corner", "pursuer_0")
    pol.reset(seed=seed)
    scal = [make("corner", "pursuer_0") for _ in range(b)]
    for i, p in enumerate(scal):
        p.reset(seed + i)
    rng = np.random.default_rng(seed)
    seen: set[tuple] = set()
    for _ in range(steps):
        state = env.world_state()
        assert (state.episode == state.episode[0]).all()  # no world restarted
        got = pol.act(None, state)
        for i, p in enumerate(scal):
            assert np.array_equal(got[i], p.act(None, state.world(i))), i
        seen |= set(zip(pol._plans.kind.tolist(), pol._plans.realisable.tolist(), strict=True))
        env.step({"pursuer_0": got, "evader_0": rng.uniform(-1, 1, (b, 2)).astype(np.float32)})
    return seen


def test_a_sequence_of_states_keeps_the_scalar_plans() -> None:
    """Stateful from the same history: plans adopted, followed, committed, dropped by drift."""
    seen = follow_sequence(BatchTrackingEnv(64, **MAPS["corner-90"], n_rays=8, max_cycles=60), 3, 30)
    assert (STRAIGHT, True) in seen


@pytest.mark.parametrize("radius", [0.1, 0.6, 1.5])
def test_straight_realisable_is_plan_realisable(radius: float) -> None:
    """The arena check of straight plans, all worlds at once, against `plan_realisable` on the
    scalar solver's `CornerSolution` (radii up to 1.5 m: many plans through O or into a wall)."""
    from vistrack.policies.corner import solve
    from vistrack.policies.corner_arena import plan_realisable
    from vistrack.policies.corner_pursuer import exact_corner

    env = BatchTrackingEnv(200, **MAPS["corner-90"], radius=min(radius, 0.5), n_rays=8)
    env.reset(seed=0)
    state = random_state(env, np.random.default_rng(int(radius * 10)), visible_only=True)
    corner = exact_corner(env.map)
    p, e = corner.to_local(state.positions[:, 0]), corner.to_local(state.positions[:, 1])
    sols = [solve(p[i], e[i], wedge_angle=corner.wedge_angle, v_e=0.8) for i in range(len(p))]
    keep = [i for i, s in enumerate(sols) if s.strategy in ("to_star", "class1")]
    first = np.array([sols[i].position(0.0) for i in keep])
    last = np.array([sols[i].position(sols[i].end_time()) for i in keep])
    got = straight_realisable(first, last, corner, state, radius)
    want = [plan_realisable(sols[i], corner, env.map, radius) for i in keep]
    assert got.tolist() == want
    assert len(keep) > 50 and (radius < 1 or not all(want))


def test_unrealisable_plans_are_kept_or_replaced_as_the_scalar_policy_does(monkeypatch) -> None:
    """The adoption rule (a plan the arena cannot carry out replaces the current plan only where
    that one cannot be carried out either): both sides' arena checks replaced by one arbitrary rule
    of the plan's start, so that every case of the rule occurs; the actions stay equal."""
    import vistrack.policies.batch.corner_map as cm
    import vistrack.policies.corner_pursuer as cp

    def rule(x: float) -> bool:
        return int(abs(x) * 1e4) % 3 != 0

    monkeypatch.setattr(cp, "plan_realisable", lambda sol, *a, **k: rule(float(sol.position(0.0)[0])))
    monkeypatch.setattr(cm, "plan_realisable", lambda sol, *a, **k: rule(float(sol.position(0.0)[0])))
    monkeypatch.setattr(cm, "straight_realisable",
                        lambda first, *a, **k: np.array([rule(float(x)) for x in first[:, 0]], dtype=bool))
    seen = follow_sequence(BatchTrackingEnv(64, **MAPS["corner-90"], n_rays=8, max_cycles=60), 5, 25)
    assert {(STRAIGHT, True), (STRAIGHT, False)} <= seen


@pytest.mark.parametrize("map_key", CORNERS)
@pytest.mark.parametrize("evader", ["tangent", "to-corner", "random", "waypoints"])
def test_episodes_side_by_side(map_key: str, evader: str) -> None:
    counts = play_side_by_side({"pursuer_0": "corner", "evader_0": evader},
                               {**MAPS[map_key], "n_rays": 8, "max_cycles": 45}, b=5, seed=21, steps=100)
    assert counts["episodes_ended"] >= 5  # auto-resets: later episodes too


def test_episodes_side_by_side_without_the_mask_and_at_other_speeds() -> None:
    play_side_by_side({"pursuer_0": "corner", "evader_0": "tangent"},
                      {**MAPS["corner-90"], "n_rays": 8, "max_cycles": 30, "v_e": 1.2, "v_p": 1.5, "dt": 0.2},
                      b=4, seed=5, steps=70, use_mask=False)


@pytest.mark.parametrize("turn, shift", [(0.9, (3.0, -2.0)), (-2.5, (-1.5, 4.0))])
def test_a_turned_and_moved_corner_map(turn: float, shift: tuple[float, float]) -> None:
    """Off the solver's frame the map's rotation enters every position and command: still exact."""
    tmap, _, _ = moved_corner(70, turn, shift)
    play_side_by_side({"pursuer_0": "corner", "evader_0": "tangent"}, {"map": tmap, "n_rays": 8, "max_cycles": 40},
                      b=4, seed=2, steps=60)
    env = BatchTrackingEnv(64, map=tmap, n_rays=8)
    env.reset(seed=0)
    state = random_state(env, np.random.default_rng(4), visible_only=True)
    got = make_batch("corner", "pursuer_0").act(None, state)
    np.testing.assert_array_equal(got, scalar_actions("corner", "pursuer_0", [None] * 64, state, [0] * 64))


def test_two_evaders_the_nearer_one_is_played() -> None:
    env = BatchTrackingEnv(48, **MAPS["corner-90"], n_evaders=2, n_rays=8)
    env.reset(seed=0)
    state = random_state(env, np.random.default_rng(9), visible_only=True)
    got = make_batch("corner", "pursuer_0").act(None, state)
    np.testing.assert_array_equal(got, scalar_actions("corner", "pursuer_0", [None] * 48, state, [0] * 48))


def test_class2_plans_are_the_scalar_solvers_objects(monkeypatch) -> None:
    """Class-2 worlds keep the scalar `CornerSolution` (OBJECT plans); a solver error is counted
    per world, as each scalar copy counts its own."""
    import vistrack.policies.corner_pursuer as cp
    from vistrack.baselines.evaluation.stress import StressConfig, draw_start
    from vistrack.envs.tracking import TrackingEnv

    cfg = StressConfig(starts="class2", speed_ratio=1.3, wedge_deg=50.0)
    sampler = TrackingEnv(**cfg.env_kwargs())
    starts = [draw_start(sampler, s, cfg)[0] for s in range(6)]
    env = BatchTrackingEnv(6, **cfg.env_kwargs(), n_rays=8)
    env.reset(seed=0, options={a: np.array([s[a] for s in starts]) for a in ("pursuer_0", "evader_0")})
    state = env.world_state()
    pol = make_batch("corner", "pursuer_0")
    got = pol.act(None, state)
    np.testing.assert_array_equal(got, scalar_actions("corner", "pursuer_0", [None] * 6, state, [0] * 6))
    assert (pol._plans.kind == OBJECT).all()

    def broken(*args, **kwargs):
        raise RuntimeError("no strategy (test)")

    monkeypatch.setattr(cp, "solve", broken)
    cp._MEMO.clear()
    pol = make_batch("corner", "pursuer_0")
    with pytest.warns(RuntimeWarning):
        got = pol.act(None, state)
    scal = [make("corner", "pursuer_0") for _ in range(6)]
    with pytest.warns(RuntimeWarning):
        want = np.array([p.act(None, state.world(i)) for i, p in enumerate(scal)])
    np.testing.assert_array_equal(got, want)
    assert pol.solver_errors.tolist() == [p.solver_errors for p in scal] == [1] * 6
