"""Residual learned policies (`vistrack.baselines.sb3.residual`): a base's action plus a bounded
learned correction, one learned policy wherever a policy plays (scalar, batched, training env).

The checks are independent of the code under test: the disc projection is recomputed with complex
numbers, a residual model whose correction is zero must play its base's episodes exactly (the base
played on its own), and a constant correction must give, at every step, the base's own action
(a second, separate base policy fed the same observations) plus the correction, projected."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from vistrack.baselines.sb3.residual import combine  # noqa: E402
from vistrack.baselines.sb3.train_config import TrainConfig  # noqa: E402
from vistrack.envs.errors import InputError  # noqa: E402

TINY_MAP = {"name": "tiny", "bounds": [0, 0, 8, 8], "obstacles": [[[3, 3], [5, 3], [5, 5], [3, 5]]]}
HYPER = {"n_steps": 16, "batch_size": 32, "n_epochs": 2}
ENV = {"max_cycles": 60}


def _disc(z: complex) -> complex:
    return z / abs(z) if abs(z) > 1 else z


def test_combine_is_the_base_plus_the_clipped_correction_projected_into_the_disc():
    rng = np.random.default_rng(0)
    base = rng.uniform(-1.2, 1.2, (500, 2)).astype(np.float32)
    corr = rng.uniform(-2, 2, (500, 2)).astype(np.float32)
    for scale in (0.25, 0.5, 1.0):
        got = combine(base, corr, scale)
        for (bx, by), (cx, cy), (gx, gy) in zip(base, corr, got, strict=True):
            z = _disc(complex(bx, by) + scale * complex(min(max(cx, -1), 1), min(max(cy, -1), 1)))
            assert abs(complex(gx, gy) - z) < 1e-6
        assert got.dtype == np.float32 and np.all(np.hypot(got[:, 0], got[:, 1]) <= 1 + 1e-6)
        one = combine(base[3], corr[3], scale)  # a single action: same numbers as its row
        assert one.shape == (2,) and np.array_equal(one, got[3])


@pytest.fixture(scope="module")
def tiny(tmp_path_factory) -> str:
    path = tmp_path_factory.mktemp("map") / "tiny.json"
    path.write_text(json.dumps(TINY_MAP))
    return str(path)


@pytest.fixture(scope="module")
def residual_model(tiny, tmp_path_factory) -> Path:
    """A residual pursuer on field-time, trained a few steps through `vistrack train`'s code."""
    from vistrack.baselines.sb3.train import train

    out = tmp_path_factory.mktemp("residual")
    config = TrainConfig(role="pursuer", against=("to-corner", "waypoints"), map=tiny, steps=64, n_envs=4,
                         hyper=HYPER, eval_every=0, final_eval_episodes=1, checkpoint_every=0, env=ENV,
                         residual="field-time", residual_scale=0.5, name="res")
    result = train(config, out, progress=False)
    assert result.sidecar["residual"] == {"base": "field-time", "scale": 0.5}
    return result.model_path


def _with_correction(model_path: Path, dest: Path, correction: tuple[float, float]) -> str:
    """A copy of the model whose deterministic output is the constant `correction`."""
    import shutil

    import torch
    from stable_baselines3 import PPO

    model = PPO.load(str(model_path), device="cpu")
    with torch.no_grad():
        model.policy.action_net.weight.zero_()
        model.policy.action_net.bias.copy_(torch.tensor(correction))
    target = dest / "fixed.zip"
    model.save(str(target))
    shutil.copy2(model_path.with_suffix(".json"), target.with_suffix(".json"))
    return str(target)


def _live(tiny: str) -> dict:
    from vistrack.baselines.sb3.adapters import live_env_kwargs
    from vistrack.baselines.sb3.train import env_kwargs

    return live_env_kwargs(env_kwargs(TrainConfig(role="pursuer", against=("to-corner",), map=tiny, env=ENV)))


def test_zero_correction_plays_the_base_exactly(residual_model, tiny, tmp_path):
    from vistrack.baselines.sb3.population_eval import play_matchup
    from vistrack.policies.play import play
    from vistrack.policies.starts import sample_starts

    zero = _with_correction(residual_model, tmp_path, (0.0, 0.0))
    live = _live(tiny)
    seeds = list(range(4_000_000, 4_000_012))
    starts = sample_starts(live, seeds)
    for evader in ("to-corner", "waypoints"):
        batched = play_matchup(zero, evader, live, seeds, starts)
        assert batched == play_matchup("field-time", evader, live, seeds, starts)
        scalar = [r.tracking_time for r in play({"pursuer_0": zero, "evader_0": evader}, seeds,
                                                env_kwargs=live, starts=starts)]
        assert scalar == batched[0]


def test_constant_correction_is_added_to_the_bases_own_action_at_every_step(residual_model, tiny, tmp_path):
    from vistrack.baselines.sb3.adapters import load_policy
    from vistrack.envs.tracking import TrackingEnv
    from vistrack.policies.registry import make

    c = (0.9, -1.7)  # the y component is clipped to -1
    fixed = load_policy(_with_correction(residual_model, tmp_path, c), "pursuer_0")
    base, evader = make("field-time", "pursuer_0"), make("to-corner", "evader_0")
    env = TrackingEnv(**_live(tiny))
    obs, _ = env.reset(seed=11)
    for p in (fixed, base, evader):
        p.reset(11)
    steps = 0
    while env.agents:
        state = env.world_state()
        want = _disc(complex(*base.act(obs["pursuer_0"], state)) + 0.5 * _disc(complex(0.9, -1.0)))
        got = fixed.act(obs["pursuer_0"], state)
        assert abs(complex(*got) - want) < 1e-6
        obs, *_ = env.step({"pursuer_0": got, "evader_0": evader.act(obs["evader_0"], state)})
        steps += 1
    assert steps > 5


def test_batched_form_equals_the_scalar_policy_episode_by_episode(residual_model, tiny, tmp_path):
    from vistrack.baselines.sb3.population_eval import play_matchup
    from vistrack.policies.play import play
    from vistrack.policies.starts import sample_starts

    fixed = _with_correction(residual_model, tmp_path, (0.4, 0.3))
    live = _live(tiny)
    seeds = list(range(4_000_100, 4_000_110))
    starts = sample_starts(live, seeds)
    times, _ = play_matchup(fixed, "to-corner", live, seeds, starts)
    scalar = [r.tracking_time for r in play({"pursuer_0": fixed, "evader_0": "to-corner"}, seeds,
                                            env_kwargs=live, starts=starts)]
    assert times == scalar


def test_training_env_plays_the_base_plus_the_learners_correction(tiny):
    """`BatchVecEnv(residual=...)` driven by zero corrections moves the worlds as the base itself does
    (a second `BatchVecEnv` whose learner plays the base's batched actions)."""
    from vistrack.baselines.sb3.batch_vec_env import BatchVecEnv
    from vistrack.policies import make_batch

    live = _live(tiny)
    res = BatchVecEnv("pursuer", ["to-corner"], 6, residual=("field-time", 0.5), **live)
    plain = BatchVecEnv("pursuer", ["to-corner"], 6, **live)
    base = make_batch("field-time", "pursuer_0")
    res.seed(5), plain.seed(5)
    o1, o2 = res.reset(), plain.reset()
    base.reset(seed=5)
    for _ in range(40):
        assert np.array_equal(o1, o2)
        a = np.zeros((6, 2), np.float32)
        act = base.act(plain._obs["pursuer_0"], plain.world_state()).astype(np.float64)
        norm = np.hypot(act[:, 0], act[:, 1])[:, None]
        act = np.where(norm > 1, act / np.maximum(norm, 1), act).astype(np.float32)  # full speed at most
        o1, r1, d1, _ = res.step(a)
        o2, r2, d2, _ = plain.step(act)
        assert np.array_equal(r1, r2) and np.array_equal(d1, d2)
        if d1.any():
            base.reset(mask=d1)
    res.close(), plain.close()


def test_bad_residual_settings_are_one_line_errors(tiny):
    from vistrack.baselines.sb3.population_config import PopulationConfig
    from vistrack.baselines.sb3.residual import check_base, residual_of

    with pytest.raises(ValueError, match="warm_start"):  # pydantic's ValidationError wraps the InputError
        TrainConfig(role="pursuer", against=("tangent",), residual="field-time", warm_start="field-time")
    with pytest.raises(ValueError, match="vec='batch'"):
        TrainConfig(role="pursuer", against=("tangent",), residual="field-time", vec="dummy")
    with pytest.raises(ValueError, match="excludes --pursuer-warm-start"):
        PopulationConfig(pursuer_residual="field-time", pursuer_warm_start="field-time")
    with pytest.raises(InputError, match="residual base 'nobody'"):
        check_base("nobody", "pursuer_0")
    with pytest.raises(InputError, match="residual base 'to-corner'"):
        check_base("to-corner", "pursuer_0")  # an evader policy cannot be a pursuer's base
    with pytest.raises(InputError, match="residual must be"):
        residual_of({"residual": {"base": "field-time", "scale": -1}})
    assert residual_of({"residual": None}) is None and residual_of({}) is None


def test_population_pursuers_are_residual_and_evaders_not(tmp_path):
    from vistrack.baselines.sb3 import population as pop
    from vistrack.baselines.sb3.population_config import PopulationConfig

    config = PopulationConfig(map="pillars", pursuer_residual="field-time", pursuer_residual_scale=0.3)
    for g in (1, 2):
        pursuer, evader = pop.stages(config, tmp_path, g)
        a, b = pop.train_config(config, pursuer), pop.train_config(config, evader)
        assert (a.residual, a.residual_scale, a.warm_start) == ("field-time", 0.3, None)
        assert b.residual is None
