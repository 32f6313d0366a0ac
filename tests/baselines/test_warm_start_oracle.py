"""The per-start oracle teacher: the same starts whatever plays, the choice replayed in the scalar
env, the data it clones, the run that records it, and its errors."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from vistrack.baselines.sb3.warm_start_oracle import (  # noqa: E402
    best_teacher,
    choices,
    dagger_data,
    oracle_data,
)
from vistrack.envs.errors import InputError  # noqa: E402

CORNER = dict(map="corner", radius=0.01, max_cycles=300)


def test_best_teacher_takes_the_soonest_escape_and_refuses_to_guess():
    assert best_teacher([(40, True, True), (30, True, True)]) == 1
    assert best_teacher([(30, True, True), (30, True, True)]) == 0           # a tie: the first listed
    assert best_teacher([(40, True, True), (300, False, True)]) == 0         # the other ran to the limit
    assert best_teacher([(300, False, True), (300, False, True)]) == 0       # nobody escapes: the first
    assert best_teacher([(40, True, True), (39, False, False)]) is None      # cut at 39: might escape at 40 or sooner
    assert best_teacher([(40, True, True), (40, False, False)]) == 0         # cut at 40: escapes after 41 at best
    assert best_teacher([(40, True, True), None]) is None                     # the other never reached the start
    assert best_teacher([(300, False, True), (10, False, False)]) is None


def _collect(names, decisions=8 * 400, seed=11, actor=None):
    from vistrack.baselines.sb3.batch_vec_env import BatchVecEnv
    from vistrack.baselines.sb3.warm_start import collect

    venv = BatchVecEnv("evader", ("corner",), 8, starts="finite", **CORNER)
    try:
        return collect(venv, names, decisions, 0.99, seed, actor=actor), list(venv.agents)
    finally:
        venv.close()


@pytest.fixture(scope="module")
def runs():
    return [_collect("tangent")[0], _collect("to-corner")[0]]


def test_collections_of_one_seed_meet_the_same_starts_whatever_plays(runs):
    a, b = runs
    starts_a = {(int(i), int(k)): s for i, k, s in zip(a["ep_world"], a["ep_index"], a["ep_start"], strict=True)}
    starts_b = {(int(i), int(k)): s for i, k, s in zip(b["ep_world"], b["ep_index"], b["ep_start"], strict=True)}
    common = starts_a.keys() & starts_b.keys()
    assert len(common) >= 16
    assert all(np.array_equal(starts_a[s], starts_b[s]) for s in common)
    # the teachers play differently from them (else the test proves nothing)
    assert sorted(a["ep_decisions"][a["ep_finished"]]) != sorted(b["ep_decisions"][b["ep_finished"]])


def test_the_choice_is_the_soonest_escape_replayed_in_the_scalar_env(runs):
    """Each decided start replayed by every teacher in the scalar env (`play`): the teacher chosen
    escapes there no later than the other, at the step the collection recorded."""
    from vistrack.policies.play import play

    choice = choices(runs)
    agents = ["pursuer_0", "evader_0"]
    picked = sorted(choice)[:10]
    assert len({choice[s] for s in picked}) == 2  # each teacher chosen somewhere (else the test proves little)
    start_of = {(int(i), int(k)): s for i, k, s in zip(runs[0]["ep_world"], runs[0]["ep_index"], runs[0]["ep_start"],
                                                        strict=True)}
    starts = {n: {a: tuple(start_of[s][m]) for m, a in enumerate(agents)} for n, s in enumerate(picked)}
    escape = {}
    for name in ("tangent", "to-corner"):
        eps = play({"pursuer_0": "corner", "evader_0": name}, list(starts), env_kwargs=CORNER, starts=starts)
        escape[name] = [ep.steps + 1 if ep.winner == "evader" else math.inf for ep in eps]
    for n, s in enumerate(picked):
        t = [escape["tangent"][n], escape["to-corner"][n]]
        j = choice[s]
        assert t[j] == min(t), (s, t, j)
        recorded = dict(zip(zip(runs[j]["ep_world"].tolist(), runs[j]["ep_index"].tolist(), strict=True),
                            runs[j]["ep_decisions"].tolist(), strict=True))[s]
        assert math.isinf(t[j]) or t[j] == recorded


def test_oracle_data_is_each_teachers_own_decisions_on_its_starts(runs):
    choice = choices(runs)
    data = oracle_data(runs, choice)
    expect = 0
    for j, run in enumerate(runs):
        keys = list(zip(run["world"].tolist(), run["episode"].tolist(), strict=True))
        mine = np.array([choice.get(key) == j for key in keys])
        expect += int(mine.sum())
        rows = {tuple(np.round(o, 6)) for o in run["obs"][mine]}
        assert rows <= {tuple(np.round(o, 6)) for o in data["obs"]}
    assert len(data["obs"]) == len(data["actions"]) == expect
    assert 0 < len(data["returns"]) == len(data["returns_obs"]) <= expect


def test_dagger_keeps_the_chosen_teachers_label_on_the_clones_states():
    played, _ = _collect(["tangent", "to-corner"], actor=lambda obs: np.zeros((len(obs), 2), np.float32))
    assert played["labels"].shape == (2, len(played["obs"]), 2)
    assert np.array_equal(played["labels"][0], played["actions"])
    keys = list(zip(played["world"].tolist(), played["episode"].tolist(), strict=True))
    choice = {key: n % 2 for n, key in enumerate(sorted(set(keys))) if n % 3}  # any choice, some starts undecided
    data = dagger_data(played, choice)
    kept = [n for n, key in enumerate(keys) if key in choice]
    assert len(data["obs"]) == len(kept) < len(keys)
    want = np.array([played["labels"][choice[keys[n]], n] for n in kept])
    assert np.array_equal(data["actions"], want)


def test_a_run_with_two_teachers_records_the_oracle(tmp_path):
    from vistrack.baselines.sb3.train import TrainConfig, train
    from vistrack.envs.params import GameParams

    cfg = TrainConfig(role="evader", against=("corner",), map="corner", steps=64, n_envs=8, eval_every=0,
                      final_eval_episodes=2, checkpoint_every=0, starts="finite", action_repeat=1,
                      game=GameParams(radius=0.01, max_cycles=300), hyper={"n_steps": 8, "batch_size": 64},
                      warm_start="tangent,to-corner", warm_start_decisions=8 * 400, warm_start_epochs=2,
                      warm_start_dagger=1)
    warm = train(cfg, tmp_path / "run", progress=False).sidecar["warm_start"]
    assert warm["teacher"] == "tangent,to-corner" and len(warm["chosen"]) == 2
    assert sum(warm["chosen"]) == warm["episodes"] > 0 and len(warm["clone_win_rates"]) == 1
    assert warm["teacher_win_rate"] >= max(warm["teacher_win_rates"])  # the oracle is the best of both per start


def test_oracle_errors_name_the_culprit(tmp_path):
    from vistrack.baselines.sb3.train import TrainConfig, train

    base = dict(map="corner", steps=64, n_envs=8, eval_every=0, final_eval_episodes=2, checkpoint_every=0,
                starts="finite", hyper={"n_steps": 8, "batch_size": 64})
    with pytest.raises(InputError, match="a teacher named twice"):
        train(TrainConfig(role="evader", against=("corner",), warm_start="tangent,tangent", **base),  # type: ignore[arg-type]
              tmp_path / "a", progress=False)
    with pytest.raises(InputError, match="for an evader learner"):
        train(TrainConfig(role="pursuer", against=("tangent",), warm_start="corner,greedy", **base),  # type: ignore[arg-type]
              tmp_path / "b", progress=False)
    with pytest.raises(InputError, match="unknown evader policy .nope."):
        train(TrainConfig(role="evader", against=("corner",), warm_start="tangent,nope", **base),  # type: ignore[arg-type]
              tmp_path / "c", progress=False)
