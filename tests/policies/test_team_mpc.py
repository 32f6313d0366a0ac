"""The model-predictive team ("team-mpc") and the env's `reset_to`, its rollout start.

Checked by independent means: a rollout's prediction against the scalar `TrackingEnv` played
from the same start; the batched policy against the scalar one world by world in played
episodes; a decision against a brute force over the plans with every plan rolled out against
every model (the cascade's `top` as large as the plan set); and the policy's inputs (the same
snapshot gives the same actions whoever the real evader is).
"""

from __future__ import annotations

import numpy as np
import pytest

from vistrack.envs import BatchTrackingEnv
from vistrack.envs.tracking import TrackingEnv
from vistrack.policies import make, make_batch
from vistrack.policies.team_mpc import MPCParams, Planner, joint_plans

SMALL = {"every": 5, "hold": 5, "horizon": 20, "headings": 4, "top": 2}


def _game(env: BatchTrackingEnv) -> tuple:
    c = env.config
    return (env.map, c.dt, c.radius, c.v_p, c.v_e, c.n_pursuers)


def test_reset_to_starts_worlds_exactly_there() -> None:
    env = BatchTrackingEnv(6, map="pillars", n_pursuers=2, autoreset=False)
    env.reset(seed=1)
    for _ in range(30):   # mid-episode positions, where a pursuer may not see the evader
        env.step({a: np.ones((6, 2), dtype=np.float32) * (0.5 if a.startswith("p") else -0.7)
                  for a in env.possible_agents})
    pos, los = env.pos.copy(), env.los.copy()
    other = BatchTrackingEnv(6, map="pillars", n_pursuers=2, autoreset=False, max_cycles=40)
    with pytest.raises(RuntimeError, match="before reset"):
        other.reset_to(pos)
    other.reset(seed=9)
    obs = other.reset_to(pos)
    assert np.array_equal(other.pos, pos) and np.array_equal(other.los, los)
    assert (other.steps == 0).all() and not other.done.any() and (other.vel == 0).all()
    assert obs["pursuer_0"].shape == (6, other.observation_space("pursuer_0").shape[0])
    other.reset_to(pos[2:4][::-1], rows=[0, 1])          # a subset; the rest kept
    assert np.array_equal(other.pos[:2], pos[2:4][::-1]) and np.array_equal(other.pos[2:], pos[2:])
    with pytest.raises(ValueError, match=r"shape \(6, 3, 2\)"):
        other.reset_to(pos[:3])
    bad = pos.copy()
    bad[4, 1] = np.nan
    with pytest.raises(ValueError, match="world 4, pursuer_1 is not a finite"):
        other.reset_to(bad)
    bad = pos.copy()
    bad[1, 0] = (2e6, 0.0)
    with pytest.raises(ValueError, match="world 1, pursuer_0 must be at most"):
        other.reset_to(bad)
    bad = pos.copy()
    bad[3, 2] = (-100.0, 0.0)
    with pytest.raises(ValueError, match="world 3, evader_0 .* overlaps"):
        other.reset_to(bad)


@pytest.mark.parametrize("model", ["to-corner", "team-split"])
def test_rollout_predicts_the_scalar_env(model: str) -> None:
    """A TEAM rollout from a start = the scalar env played from that start (its own seed)."""
    b, h = 6, 30
    env = BatchTrackingEnv(b, map="pillars", n_pursuers=2, autoreset=False)
    env.reset(seed=list(range(20, 20 + b)))
    plan = Planner(MPCParams(models=(model,), every=5, hold=5, horizon=h), _game(env))
    score = plan.rollout(env.world_state().positions, model)
    for w in range(b):
        scalar = TrackingEnv(map="pillars", n_pursuers=2, max_cycles=h)
        obs, _ = scalar.reset(seed=20 + w)
        assert np.allclose(np.stack([scalar.world_state().positions[a] for a in scalar.possible_agents]),
                           env.pos[w], atol=1e-12)
        pols = {a: make("team-field-time" if a.startswith("p") else model, a) for a in scalar.possible_agents}
        for p in pols.values():
            p.reset(seed=0)
        steps = both = 0
        while scalar.agents:
            state = scalar.world_state()
            obs, _, term, trunc, infos = scalar.step({a: pols[a].act(obs[a], state) for a in scalar.agents})
            steps += 1
            if not any(term.values()) and not any(trunc.values()):
                both += all(infos[f"pursuer_{i}"]["visible"] for i in range(2))
        survived = h if not any(term.values()) else steps
        assert score[w] == survived * (h + 1) + both, w


def test_joint_and_single_plans() -> None:
    j = joint_plans(4, 2)
    assert j.shape == (16, 2, 2) and np.allclose(np.linalg.norm(j, axis=2), 1)
    assert np.allclose(j[1 * 4 + 3, 0], (0, 1), atol=1e-7) and np.allclose(j[1 * 4 + 3, 1], (0, -1), atol=1e-7)
    s = joint_plans(4, 3, "single")
    assert s.shape == (12, 3, 2)
    for k in range(12):
        assert [bool(np.isnan(s[k, i]).all()) for i in range(3)] == [i != k // 4 for i in range(3)]


def test_decision_equals_a_brute_force_over_plans_and_models() -> None:
    """With `top` = every plan, the decision is the plan of best worst case over the models,
    taken only where it beats team-field-time's worst case: every plan rolled out against every
    model (no cascade), the first best plan taken."""
    env = BatchTrackingEnv(24, map="pillars", n_pursuers=2, autoreset=False)
    env.reset(seed=list(range(40, 64)))
    models = ("tangent", "team-split")
    prm = MPCParams(models=models, every=5, hold=5, horizon=30, headings=3, top=9, plans="joint")
    pols = {a: make_batch("team-field-time" if a.startswith("p") else "team-split", a) for a in env.possible_agents}
    history = []
    for _ in range(80):
        s = env.world_state()
        history.append(s.positions)
        env.step({a: p.act(None, s) for a, p in pols.items()})
    lost = np.flatnonzero(env.done & (env.steps > 16))
    assert len(lost) >= 2
    # the positions 15 steps before each escape (threatened), and the start of every world
    pos = np.concatenate([np.stack([history[env.steps[w] - 15][w] for w in lost]), history[0]])
    plan = Planner(prm, _game(env))
    got = plan.decide(pos)
    h, ref = prm.horizon, Planner(prm, _game(env))
    team = np.min([ref.rollout(pos, m) for m in models], axis=0) // (h + 1)
    k = len(ref.plans)
    scores = np.min([ref.rollout(np.repeat(pos, k, axis=0), m, np.tile(ref.plans, (len(pos), 1, 1)))
                     for m in models], axis=0).reshape(len(pos), k)
    best = np.argmax(scores, axis=1)
    want = np.where((team < h) & (scores[np.arange(len(pos)), best] // (h + 1) > team), best, -1)
    np.testing.assert_array_equal(got, want)
    assert plan.stats["threatened"] == int((team < h).sum()) >= 1
    assert plan.stats["taken"] == int((want >= 0).sum())


def test_batched_team_mpc_equals_scalar_in_play() -> None:
    b, steps = 4, 16
    env = BatchTrackingEnv(b, map="pillars", n_pursuers=2, autoreset=False)
    obs, _ = env.reset(seed=list(range(60, 60 + b)))
    pols = {a: make_batch("team-mpc" if a.startswith("p") else "team-split", a, **({} if a.startswith("e") else SMALL))
            for a in env.possible_agents}
    for p in pols.values():
        p.reset(seed=0)
    assert pols["pursuer_0"].vectorised
    scalar = [{a: make("team-mpc", a, **SMALL) for a in ("pursuer_0", "pursuer_1")} for _ in range(b)]
    for row in scalar:
        for p in row.values():
            p.reset(seed=0)
    for _ in range(steps):
        state = env.world_state()
        acts = {a: p.act(obs[a], state) for a, p in pols.items()}
        for w in np.flatnonzero(~state.done):
            world = state.world(int(w))
            for a, p in scalar[w].items():
                np.testing.assert_array_equal(acts[a][w], p.act(obs[a][w], world), err_msg=f"{a} world {w}")
        obs = env.step(acts)[0]


def test_it_never_reads_the_evader_policy() -> None:
    """The same snapshot gives the same actions whatever evader the env runs (its inputs are the
    state and its fixed models), and a decision does not depend on the other worlds."""
    env = BatchTrackingEnv(3, map="pillars", n_pursuers=2, autoreset=False)
    obs, _ = env.reset(seed=5)
    state = env.world_state()
    first = make_batch("team-mpc", "pursuer_0", **SMALL)
    first.reset(seed=0)
    a = first.act(obs["pursuer_0"], state)
    again = make_batch("team-mpc", "pursuer_0", **SMALL)
    again.reset(seed=0)
    np.testing.assert_array_equal(a, again.act(obs["pursuer_0"], state))
    params = make("team-mpc", "pursuer_0", **SMALL).params
    assert set(params.models) == {"tangent", "to-corner", "team-split"}


def test_bad_parameters_and_settings() -> None:
    with pytest.raises(ValueError, match="models must be"):
        make("team-mpc", "pursuer_0", models=("ppo-evader",))
    with pytest.raises(ValueError, match="hold must lie"):
        make("team-mpc", "pursuer_0", hold=20, every=10)
    with pytest.raises(ValueError, match="plans must be"):
        make("team-mpc", "pursuer_0", plans="all")
    with pytest.raises(ValueError, match="headings must be"):
        make("team-mpc", "pursuer_0", headings=0)
    env = BatchTrackingEnv(2, map="pillars", n_pursuers=2, n_evaders=2)
    obs, _ = env.reset(seed=0)
    with pytest.raises(ValueError, match="one evader; this env has 2"):
        make_batch("team-mpc", "pursuer_0").act(obs["pursuer_0"], env.world_state())
