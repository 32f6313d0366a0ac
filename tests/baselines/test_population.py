"""`vistrack population`: the iterated-best-response loop end to end on a tiny map, its resume, its seeds."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from vistrack.baselines.cli.main import main  # noqa: E402
from vistrack.baselines.sb3 import population as pop  # noqa: E402
from vistrack.baselines.sb3.population_config import EVAL_BASE, PopulationConfig  # noqa: E402
from vistrack.envs.errors import InputError  # noqa: E402

# An 8 m room with one 2 m block and 2 s games: a generation trains and plays in seconds.
TINY_MAP = {"name": "tiny", "bounds": [0, 0, 8, 8], "obstacles": [[[3, 3], [5, 3], [5, 5], [3, 5]]]}
HYPER = {"n_steps": 16, "batch_size": 32, "n_epochs": 2}


@pytest.fixture
def tiny_map(tmp_path: Path) -> str:
    path = tmp_path / "tiny.json"
    path.write_text(json.dumps(TINY_MAP))
    return str(path)


def step_capped(tiny_map: str, generations: int = 2, **kw: object) -> PopulationConfig:
    """Training ends at `max_steps` (a budget of minutes is never reached): deterministic runs."""
    return PopulationConfig(**{"map": tiny_map, "generations": generations, "minutes_per_model": 30.0,
                               "max_steps": 128, "pool": ("to-corner", "waypoints"), "analytic": ("field-time",),
                               "episodes": 4, "num_envs": 4, "checkpoint_every": 64, "pursuer_hyper": HYPER,
                               "evader_hyper": HYPER, "evader_recipe": "defaults", "env": {"max_cycles": 40},
                               **kw})  # type: ignore[arg-type]


def matchups(out: Path) -> dict[tuple[str, str], dict]:
    rows = [json.loads(line) for line in (out / "matchups.jsonl").read_text().splitlines()]
    keyed = {(r["pursuer"], r["evader"]): r for r in rows}
    assert len(keyed) == len(rows), "a matchup was played twice"
    return keyed


def test_cli_runs_three_generations_and_reports_worst_cases(tmp_path, tiny_map, capsys):
    out = tmp_path / "pop"
    rc = main(["population", "--map", tiny_map, "--generations", "3", "--minutes-per-model", "0.02",
               "--episodes", "4", "--num-envs", "4", "--env", "max_cycles=40", "--checkpoint-every", "64",
               "--pursuer-hyper", *(f"{k}={v}" for k, v in HYPER.items()),
               "--evader-hyper", *(f"{k}={v}" for k, v in HYPER.items()), "--evader-recipe", "defaults",
               "--out", str(out), "--no-progress"])
    assert rc == 0
    assert "final pursuer ppo-pursuer-gen3" in capsys.readouterr().out
    rep = json.loads((out / "report.json").read_text())
    assert [g["generation"] for g in rep["generations"]] == [1, 2, 3]
    assert (out / "report.md").read_text().count("| `ppo-pursuer-gen") >= 3
    assert (out / "worst_case.png").stat().st_size > 10_000
    rows = matchups(out)
    for (pursuer, evader), row in rows.items():  # off the corner game the adversary plays tangent
        if evader == "adversary":
            assert row["times"] == rows[(pursuer, "tangent")]["times"], pursuer
    first = json.loads((out / "gen-1" / "generation.json").read_text())["models"][0]
    assert first["against"] == ["tangent", "to-corner", "waypoints", "tangent"]  # trained on its vectorised equal
    for g in rep["generations"]:
        pool = g["evader_pool"]
        assert pool == ["tangent", "to-corner", "waypoints", "adversary",
                        *(f"ppo-evader-gen{h}-0" for h in range(1, g["generation"] + 1))]
        # independently of the report's code: the least mean of the raw times over the pool
        for pursuer, worst in [(g["pursuer"], g["pursuer_worst_case"]),
                               *((p, g["analytic_worst_case"][p]) for p in ("corner", "field-distance", "field-time"))]:
            means = {e: float(np.mean(rows[(pursuer, e)]["times"])) for e in pool}
            assert worst["tracking_time"] == pytest.approx(min(means.values()))
            assert means[worst["evader"]] == pytest.approx(min(means.values()))
            assert worst["tracking_time_ci"][0] <= worst["tracking_time"] <= worst["tracking_time_ci"][1]
        side = json.loads((out / f"gen-{g['generation']}" / "generation.json").read_text())
        assert {m["name"] for m in side["models"]} == {f"ppo-pursuer-gen{g['generation']}",
                                                       f"ppo-evader-gen{g['generation']}-0"}
        assert side["budget"]["minutes_per_model"] == 0.02 and side["versions"]["torch"]
        assert side["config"]["generations"] == 3 and side["eval_seeds"] == [EVAL_BASE, 4]
        for m in side["models"]:
            assert (out / m["model"]).is_file() and m["steps"] > 0
            assert m["warm_start"] == (None if g["generation"] == 1 else m["name"].replace(
                f"gen{g['generation']}", f"gen{g['generation'] - 1}"))
    for verdict in rep["goal"].values():
        mine, other = rep["final_worst_case"], verdict["analytic_worst_case"]
        expected = "better, intervals separated" if mine["tracking_time_ci"][0] > other["tracking_time_ci"][1] else \
            "worse, intervals separated" if mine["tracking_time_ci"][1] < other["tracking_time_ci"][0] else \
            "intervals overlap"
        assert verdict["verdict"].startswith(expected)


def test_interrupted_run_resumes_to_the_uninterrupted_result(tmp_path, tiny_map, monkeypatch):
    """Interrupt in generation 2's evaluation, resume: nothing finished is redone, the result is the same."""
    config = step_capped(tiny_map)
    whole = pop.run_population(config, tmp_path / "a", progress=False, log=lambda s: None)
    expected = matchups(tmp_path / "a")

    real, calls = pop.play_missing, []

    def interrupted(store, pairs, *args, **kwargs):
        calls.append(len(pairs))
        if len(calls) == 2:  # generation 2: play one matchup, then the user presses Ctrl-C
            real(store, pairs[:1], *args, **kwargs)
            raise KeyboardInterrupt
        return real(store, pairs, *args, **kwargs)

    monkeypatch.setattr(pop, "play_missing", interrupted)
    b = tmp_path / "b"
    with pytest.raises(KeyboardInterrupt):
        pop.run_population(config, b, progress=False, log=lambda s: None)
    monkeypatch.setattr(pop, "play_missing", real)
    kept = {p: p.stat().st_mtime_ns for p in b.rglob("*.zip") if "checkpoints" not in p.parts}
    assert len(kept) == 4  # both generations' models were trained before the interrupt
    before = matchups(b)
    with pytest.raises(InputError, match="already holds a population run"):
        pop.run_population(config, b, progress=False)
    logged: list[str] = []
    resumed = pop.run_population(config, b, resume=True, progress=False, log=logged.append)
    assert "skipped" in logged[0]  # generation 1 was finished: not redone
    assert {p: p.stat().st_mtime_ns for p in kept} == kept  # no model retrained
    after = matchups(b)
    assert all(after[k] == v for k, v in before.items())  # no matchup replayed
    assert after == expected  # the same episodes as the uninterrupted run
    assert resumed["generations"] == whole["generations"]


def test_training_interrupted_mid_run_resumes_from_its_checkpoint(tmp_path, tiny_map, monkeypatch):
    from vistrack.baselines.sb3 import train as train_module
    from vistrack.baselines.sb3.callbacks import Deadline

    class CtrlC(Deadline):
        def _on_step(self) -> bool:
            if self.model.num_timesteps >= 96:
                raise KeyboardInterrupt
            return True

    config = step_capped(tiny_map, generations=1, minutes_per_model=0.5, max_steps=160)
    monkeypatch.setattr(train_module, "_deadline", lambda s, *rest: [CtrlC(s)])
    with pytest.raises(KeyboardInterrupt):
        pop.run_population(config, tmp_path / "p", progress=False, log=lambda s: None)
    folder = tmp_path / "p" / "gen-1" / "pursuer"
    assert (folder / "checkpoints" / "ckpt_64_steps.zip").is_file() and not (folder / "ppo-pursuer-gen1.zip").exists()
    monkeypatch.undo()
    pop.run_population(config, tmp_path / "p", resume=True, progress=False, log=lambda s: None)
    meta = json.loads((folder / "ppo-pursuer-gen1.json").read_text())
    assert 160 <= meta["steps"] < 160 + 64  # continued from step 64 to the cap, not restarted
    budget = json.loads((folder / "budget.json").read_text())
    assert 0 < budget["spent_s"] < budget["budget_s"] == 30.0  # the time up to the checkpoint counted


def test_evaluation_seeds_are_never_training_seeds(tmp_path, tiny_map, monkeypatch):
    """Record every seed an env is reset with while training and while evaluating: disjoint sets."""
    from vistrack.envs import batch as batch_pkg
    from vistrack.envs.tracking import TrackingEnv

    phase, seen = ["setup"], {"train": set(), "eval": set()}
    batch_reset, scalar_reset = batch_pkg.BatchTrackingEnv.reset, TrackingEnv.reset

    def record(seed):
        if phase[0] in seen and seed is not None:
            seen[phase[0]].update(int(s) for s in np.atleast_1d(seed))

    def batch(self, seed=None, options=None):
        record(seed)
        return batch_reset(self, seed=seed, options=options)

    def scalar(self, seed=None, options=None):
        record(seed)
        return scalar_reset(self, seed=seed, options=options)

    monkeypatch.setattr(batch_pkg.BatchTrackingEnv, "reset", batch)
    monkeypatch.setattr(TrackingEnv, "reset", scalar)
    real_stage, real_play = pop.run_stage, pop.play_missing

    def stage(*a, **k):
        phase[0] = "train"
        try:
            return real_stage(*a, **k)
        finally:
            phase[0] = "setup"

    def play(*a, **k):
        phase[0] = "eval"
        try:
            return real_play(*a, **k)
        finally:
            phase[0] = "setup"

    monkeypatch.setattr(pop, "run_stage", stage)
    monkeypatch.setattr(pop, "play_missing", play)
    pop.run_population(step_capped(tiny_map), tmp_path / "s", progress=False, log=lambda s: None)
    assert seen["eval"] == set(range(EVAL_BASE, EVAL_BASE + 4))
    assert seen["train"] and not seen["train"] & seen["eval"]


def test_bad_input_is_one_line_naming_the_culprit(tmp_path, tiny_map, capsys):
    out = tmp_path / "o"
    assert main(["population", "--map", tiny_map, "--pool", "to-corner", "no-such-evader", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "no-such-evader" in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    saved = tmp_path / "r"
    saved.mkdir()
    pop._save_state(saved, {"config": step_capped(tiny_map).to_dict(), "generations": []})
    assert main(["population", "--map", tiny_map, "--episodes", "9", "--out", str(saved), "--resume"]) == 2
    err = capsys.readouterr().err
    assert "other settings" in err and "episodes=4" in err
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x.txt").write_text("x")
    with pytest.raises(InputError, match="not empty"):
        pop.run_population(step_capped(tiny_map), tmp_path / "full", progress=False)


def test_shipped_population_spec_is_a_population_command_line():
    from vistrack.baselines.cli.main import parse
    from vistrack.baselines.sb3.shipped import MODELS_DIR, POPULATION_SHIPPED, SHIPPED

    assert POPULATION_SHIPPED and not {s.name for s in POPULATION_SHIPPED} & {s.name for s in SHIPPED}
    for spec in POPULATION_SHIPPED:
        assert (MODELS_DIR / f"{spec.name}.zip").is_file()
        assert spec.name.startswith("ppo-pursuer-") and spec.generations >= 3
        _, _, args = parse(["population", *spec.argv("runs/x")])
        assert (args.config.map, args.config.generations, args.config.minutes("pursuer"),
                args.config.minutes("evader"), args.config.evader_recipe, args.out) == \
            (spec.map, spec.generations, spec.pursuer_minutes, spec.minutes_per_model, spec.evader_recipe, "runs/x")
        assert args.config.pursuer_warm_start == spec.pursuer_warm_start
        assert (args.config.pursuer_residual, args.config.pursuer_residual_scale) == \
            (spec.pursuer_residual, spec.pursuer_residual_scale)
        assert args.config.pool == (spec.pool or PopulationConfig().pool)
        assert spec.model("runs/x").name == f"ppo-pursuer-gen{spec.generations}.zip"


def test_evaders_train_with_the_measured_recipe_unless_warm_started_from_the_last_generation(tmp_path):
    from vistrack.baselines.sb3.train_config import EVADER_RECIPE, default_teacher

    config = PopulationConfig(map="pillars", evader_hyper={"n_steps": 64})
    first, second = pop.stages(config, tmp_path, 1)[1], pop.stages(config, tmp_path, 2)[1]
    a, b = pop.train_config(config, first), pop.train_config(config, second)
    assert a.warm_start == default_teacher("pillars") == "to-corner" and second.init_from and b.warm_start is None
    for cfg in (a, b):
        assert cfg.hyper["policy_kwargs"] == EVADER_RECIPE["hyper"]["policy_kwargs"] and cfg.hyper["n_steps"] == 64
    plain = pop.train_config(PopulationConfig(map="pillars", evader_recipe="defaults"), first)
    assert plain.warm_start is None and "policy_kwargs" not in plain.hyper
    pursuer = pop.train_config(config, pop.stages(config, tmp_path, 1)[0])
    assert (pursuer.shaping, pursuer.shaping_distance, pursuer.warm_start) == (0.0, 3.0, None)


def test_pursuer_recipe_updates_often_and_clones_its_teacher_only_without_weights(tmp_path):
    from vistrack.baselines.sb3.population_config import PURSUER_RECIPE

    config = PopulationConfig(map="pillars", pursuer_warm_start="field-time", pursuer_hyper={"n_epochs": 5})
    first, second = pop.stages(config, tmp_path, 1)[0], pop.stages(config, tmp_path, 2)[0]
    a, b = pop.train_config(config, first), pop.train_config(config, second)
    assert first.init_from is None and a.warm_start == "field-time"
    assert second.init_from and b.warm_start is None  # generation 2 starts from generation 1's weights
    for cfg in (a, b):
        assert cfg.hyper["n_steps"] == PURSUER_RECIPE["hyper"]["n_steps"] == 16 and cfg.hyper["n_epochs"] == 5
    cold = PopulationConfig(map="pillars", pursuer_warm_start="field-time", warm_start=False)
    assert all(pop.train_config(cold, pop.stages(cold, tmp_path, g)[0]).warm_start == "field-time" for g in (1, 2))


def test_bad_pursuer_teacher_is_refused_before_training(tmp_path, tiny_map):
    with pytest.raises(InputError, match="nobody"):
        pop.run_population(step_capped(tiny_map, pursuer_warm_start="nobody"), tmp_path / "x", progress=False)
    assert not (tmp_path / "x" / "gen-1").exists()


def test_residual_pursuers_are_saved_reported_and_played_as_residual_models(tmp_path, tiny_map):
    from vistrack.baselines.reports.population_report import write_population_report
    from vistrack.baselines.sb3.adapters import load_policy, read_sidecar

    out = tmp_path / "res"
    pop.run_population(step_capped(tiny_map, generations=1, pursuer_residual="field-time",
                                   pursuer_residual_scale=0.4), out, progress=False)
    model = out / "gen-1" / "pursuer" / "ppo-pursuer-gen1.zip"
    assert read_sidecar(model)["residual"] == {"base": "field-time", "scale": 0.4}
    assert read_sidecar(out / "gen-1" / "evader-0" / "ppo-evader-gen1-0.zip").get("residual") is None
    policy = load_policy(model, "pursuer_0")
    assert policy.residual == ("field-time", 0.4)
    write_population_report(out)
    assert "residual policy on `field-time`" in (out / "report.md").read_text()


def test_resume_adds_joined_evaders_and_budgets_for_new_generations_only(tmp_path, tiny_map):
    """--join/--join-from on a resume: the new generation trains and is judged against the joined
    evaders (the analytic pursuers too), the finished generation's report does not change."""
    out = tmp_path / "j"
    one = pop.run_population(step_capped(tiny_map, generations=1), out, progress=False, log=lambda s: None)
    joined = step_capped(tiny_map, generations=2, join=("tangent", "random"), join_from=2, minutes_per_model=20.0)
    with pytest.raises(InputError, match="join_from=None"):  # a generation already finished cannot change
        pop.run_population(step_capped(tiny_map, generations=2, join=("random",), join_from=1), out,
                           resume=True, progress=False)
    state = pop.run_population(joined, out, resume=True, progress=False, log=lambda s: None)
    assert state["generations"][0] == one["generations"][0]
    side = json.loads((out / "gen-2" / "generation.json").read_text())
    pursuer = next(m for m in side["models"] if m["role"] == "pursuer")
    assert pursuer["against"] == ["to-corner", "waypoints", "tangent", "random", "ppo-evader-gen1-0"]
    assert side["budget"]["minutes_per_model"] == 20.0
    g2 = state["generations"][1]
    assert g2["evader_pool"] == ["to-corner", "waypoints", "tangent", "random", "ppo-evader-gen1-0",
                                 "ppo-evader-gen2-0"]
    rows = matchups(out)
    means = {e: float(np.mean(rows[("field-time", e)]["times"])) for e in g2["evader_pool"]}
    assert g2["analytic_worst_case"]["field-time"]["tracking_time"] == pytest.approx(min(means.values()))
    from vistrack.baselines.reports.population_report import write_population_report

    write_population_report(out)
    assert "From generation 2 on the pool also holds `tangent`, `random`" in (out / "report.md").read_text()
    with pytest.raises(ValueError, match="give both or neither"):
        PopulationConfig(join=("random",))
