"""The curriculum over finite-T* starts: `BatchVecEnv.t_star_max`, `TStarCurriculum`, `TrainConfig`."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from vistrack.baselines import make_vec_env  # noqa: E402
from vistrack.baselines.sb3.callbacks import TStarCurriculum  # noqa: E402
from vistrack.baselines.sb3.train_config import TrainConfig  # noqa: E402
from vistrack.policies.corner import solve  # noqa: E402
from vistrack.policies.starts import corner_game  # noqa: E402


def _t_star(venv, i: int) -> float:
    """T* of world i's current positions, solved in the corner's frame from the raw world state."""
    corner = corner_game(venv.map)
    pos = venv.world_state().world(i).positions
    p, e = corner.to_local(np.asarray(pos["pursuer_0"])), corner.to_local(np.asarray(pos["evader_0"]))
    return float(solve(p, e, wedge_angle=corner.wedge_angle, v_p=1.0, v_e=0.8).time)


def test_cap_holds_at_reset_and_at_every_episode_start():
    venv = make_vec_env("evader", "greedy", 8, map="corner", starts="finite", action_repeat=4, max_cycles=40)
    venv.t_star_max = 2.0
    venv.seed(3)
    venv.reset()
    seen = [_t_star(venv, i) for i in range(8)]
    rng = np.random.default_rng(0)
    for _ in range(30):  # short games: many episodes restart inside step()
        _, _, dones, _ = venv.step(rng.uniform(-1, 1, (8, 2)))
        seen += [_t_star(venv, int(i)) for i in np.flatnonzero(dones)]
    assert len(seen) > 16
    assert all(0 < t <= 2.0 for t in seen)


def test_without_a_cap_longer_starts_are_drawn():
    venv = make_vec_env("evader", "greedy", 32, map="corner", starts="finite")
    venv.seed(3)
    venv.reset()
    t = [_t_star(venv, i) for i in range(32)]
    assert all(math.isfinite(x) for x in t) and max(t) > 2.0


def test_t_star_bound_is_above_every_finite_t_star_drawn():
    """Sampled: the env's own random starts with finite T* never exceed the bound (R_e / v_e at the far corner)."""
    venv = make_vec_env("evader", "greedy", 64, map="corner")
    cap = make_vec_env("evader", "greedy", 1, map="corner", starts="finite").t_star_bound
    assert 10 < cap < 40
    found = []
    for seed in range(4):
        venv.seed(seed)
        venv.reset()
        found += [x for x in (_t_star(venv, i) for i in range(64)) if math.isfinite(x)]
    assert found and max(found) <= cap


def test_curriculum_cap_grows_linearly_then_is_lifted():
    venv = make_vec_env("evader", "greedy", 2, map="corner", starts="finite")
    cur = TStarCurriculum(venv, 2.0, 1000)
    end = venv.t_star_bound
    assert cur.cap(0) == 2.0
    assert cur.cap(500) == pytest.approx(2.0 + (end - 2.0) / 2)
    assert cur.cap(999) < end and math.isinf(cur.cap(1000))
    assert cur.apply(250) == venv.t_star_max == pytest.approx(2.0 + (end - 2.0) / 4)
    with pytest.raises(ValueError, match="curriculum"):
        TStarCurriculum(venv, 0.0, 10)


def test_train_applies_the_curriculum(tmp_path):
    from vistrack.baselines.sb3.train import train

    cfg = TrainConfig(role="evader", against=("greedy",), map="corner", starts="finite", steps=256, n_envs=4,
                      eval_every=0, checkpoint_every=0, final_eval_episodes=2, curriculum_t_star=1.5,
                      curriculum_steps=10_000, hyper={"n_steps": 32, "batch_size": 64, "n_epochs": 1})
    result = train(cfg, tmp_path / "run", progress=False)
    assert result.sidecar["config"]["curriculum_t_star"] == 1.5
    assert result.sidecar["config"]["curriculum_steps"] == 10_000


@pytest.mark.parametrize("fields", [dict(starts="env"), dict(starts="finite", vec="dummy")])
def test_curriculum_needs_finite_starts_on_the_batch(fields):
    with pytest.raises(ValueError, match="curriculum_t_star"):  # pydantic wraps the InputError
        TrainConfig(role="evader", against=("greedy",), map="corner", curriculum_t_star=2.0, **fields)


def test_the_corner_recipe_clones_the_adversary_with_sightline_features():
    from vistrack.baselines.sb3.train_config import EVADER_RECIPE, evader_recipe

    corner, pillars = evader_recipe("corner"), evader_recipe("pillars")
    assert (corner["warm_start"], corner["obs_sightline"]) == ("adversary", True)
    assert pillars["warm_start"] == "to-corner" and "obs_sightline" not in pillars
    assert corner["hyper"] == pillars["hyper"] == EVADER_RECIPE["hyper"]
    TrainConfig(role="evader", against=("corner",), map="corner", starts="finite", **corner)  # a valid run
