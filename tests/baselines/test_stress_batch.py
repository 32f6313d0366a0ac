"""The stress test on the batch (`run_stress(cfg, batch=True)`) plays the scalar path's episodes:
every `StressEpisode` (start, T*, escape time, per-episode horizon, violation, solver errors) and
the summary equal ``batch=False``'s, over chunks, kinds of start, evaders and a learned evader."""

from __future__ import annotations

import pytest

from vistrack.baselines.evaluation import stress
from vistrack.baselines.evaluation.stress import StressConfig, run_stress, summarise
from vistrack.envs.params import GameParams

CASES = [("tangent", 90.0, 0.8, "finite"), ("to-corner", 45.0, 0.5, "finite"), ("random", 60.0, 1.0, "env"),
         ("waypoints", 120.0, 1.2, "infinite"), ("tangent", 50.0, 1.3, "class2")]


def config(evader: str, wedge: float, ratio: float, starts: str, episodes: int = 7) -> StressConfig:
    return StressConfig(game=GameParams(dt=0.25), horizon_factor=1.2, evader=evader, wedge_deg=wedge,
                        speed_ratio=ratio, starts=starts, episodes=episodes, seed=40)


@pytest.mark.parametrize("evader, wedge, ratio, starts", CASES, ids=[f"{c[0]}-{c[3]}" for c in CASES])
def test_batch_episodes_equal_the_scalar_path(monkeypatch, evader, wedge, ratio, starts):
    monkeypatch.setattr(stress, "BATCH_CHUNK", 3)  # several chunks, the last one short
    cfg = config(evader, wedge, ratio, starts)
    batch, scalar = list(run_stress(cfg, batch=True)), list(run_stress(cfg, batch=False))
    assert batch == scalar and len(batch) == cfg.episodes
    assert len({e.horizon_steps for e in batch}) > 1  # each world its own horizon
    assert summarise(cfg, batch=True).to_dict() == summarise(cfg, batch=False).to_dict()


def test_both_outcomes_and_a_learned_evader_on_the_batch():
    cfg = StressConfig(game=GameParams(dt=0.1), horizon_factor=1.2, evader="ppo-evader-corner", episodes=8, seed=7)
    import vistrack.baselines  # noqa: F401  (registers the learned policies)

    batch, scalar = list(run_stress(cfg, batch=True)), list(run_stress(cfg, batch=False))
    assert batch == scalar
    assert {e.escape_time == float("inf") for e in batch} == {True, False}  # escapes and pursuer wins


def test_a_pursuer_without_per_world_error_counts_hands_back_to_the_scalar_path(monkeypatch):
    monkeypatch.setattr(stress, "BATCH_CHUNK", 2)
    monkeypatch.setattr(stress, "_world_errors", lambda form, b: None)
    cfg = config("tangent", 90.0, 0.8, "finite", episodes=5)
    assert list(run_stress(cfg, batch=True)) == list(run_stress(cfg, batch=False))


def test_the_corner_pursuer_plays_vectorised_and_counts_errors_per_world(monkeypatch):
    """On the batch the corner pursuer is its vectorised form (no scalar copies), whose per-world
    solver-error counts reach the episodes (the scalar path counts them per episode)."""
    import numpy as np

    from vistrack.policies.batch import make_batch

    forms = []
    real = make_batch

    def spy(name, agent, **kw):
        forms.append(real(name, agent, **kw))
        return forms[-1]

    monkeypatch.setattr("vistrack.policies.batch.make_batch", spy)
    cfg = config("tangent", 90.0, 0.8, "finite", episodes=4)
    assert list(run_stress(cfg, batch=True)) == list(run_stress(cfg, batch=False))
    pursuers = [f for f in forms if f.agent == "pursuer_0"]
    assert pursuers and all(f.vectorised and not hasattr(f, "policies") for f in pursuers)
    form = pursuers[-1]
    form.solver_errors[:] = np.arange(len(form.solver_errors))
    assert stress._world_errors(form, len(form.solver_errors)) == list(range(len(form.solver_errors)))
