"""Learned pursuers by iterated best response: a population (PSRO-style) loop over `vistrack train`.

Generation 0's evader pool is the scripted one (`PopulationConfig.pool`: tangent, to-corner,
waypoints, the adversary). Generation g = 1, 2, ...:

1. a PPO pursuer ``ppo-pursuer-gen<g>`` trains against the whole evader pool (an opponent drawn
   per world per episode, `vistrack.baselines.make_vec_env`; learned evaders batch through their
   network; off the corner game the adversary's draws play its exact equal `tangent`,
   `training_pool`), warm-started from generation g - 1's pursuer;
2. `responders` PPO best-response evaders ``ppo-evader-gen<g>-<k>`` train against it (warm-started
   from generation g - 1's k-th), and join the evader pool;
3. the matchups the generation's report needs are played on held-out paired starts
   (`vistrack.baselines.sb3.population_eval`): the new pursuer against every evader of the pool,
   the new evaders against every pursuer (learned and analytic), and at generation 1 the
   analytic pursuers against the scripted pool;
4. its sidecar ``gen-<g>/generation.json`` (config, seeds, budget reached, versions, pools,
   models, peak memory, the worst / best cases) is written and the generation is marked done in
   ``population.json``.

Every model trains for `minutes_per_model` of wall time (pursuers `pursuer_minutes` if given; the
steps each reached are recorded). Resume: a
finished model (zip + sidecar) is never retrained, a finished matchup never replayed, an
interrupted training continues from its newest checkpoint with what is left of its budget
(the time up to that checkpoint counts as spent), so an interrupted run loses at most the work
since the last checkpoint and redoes no finished generation. Memory: each stage's VecEnv and
opponents are closed before the next; the peak RSS after each stage goes into the sidecar.

Layout of ``OUT``: ``population.json`` (config and the finished generations), ``matchups.jsonl``,
``gen-<g>/pursuer/`` and ``gen-<g>/evader-<k>/`` (`vistrack train` run folders, with
``budget.json``), ``gen-<g>/generation.json``.
"""

from __future__ import annotations

import importlib.metadata
import json
import os
import resource
import shutil
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from vistrack.baselines.sb3.population_config import (
    PURSUER_RECIPE,
    PopulationConfig,
    eval_seeds,
    training_seeds,
)
from vistrack.baselines.sb3.population_eval import (
    MatchupStore,
    best_case,
    display_name,
    play_missing,
    worst_case,
)
from vistrack.envs.errors import InputError, read_json

STATE_FILE = "population.json"
BUDGET_FILE = "budget.json"


@dataclass(frozen=True)
class Stage:
    """One model of a generation: its run folder, name, role and opponents."""

    generation: int
    role: str
    name: str
    folder: Path
    against: tuple[str, ...]
    seed: int
    init_from: str | None

    @property
    def model(self) -> Path:
        return self.folder / f"{self.name}.zip"

    def done(self) -> bool:
        return self.model.is_file() and self.model.with_suffix(".json").is_file()


def pursuer_name(g: int) -> str:
    return f"ppo-pursuer-gen{g}"


def evader_name(g: int, k: int) -> str:
    return f"ppo-evader-gen{g}-{k}"


def model_path(out: Path, g: int, k: int | None = None) -> str:
    """The model path of generation g's pursuer (k None) or k-th evader, as the pools name it."""
    sub, name = ("pursuer", pursuer_name(g)) if k is None else (f"evader-{k}", evader_name(g, k))
    return str(out / f"gen-{g}" / sub / f"{name}.zip")


def evader_pool(config: PopulationConfig, out: Path, generation: int, *, own: bool = False) -> list[str]:
    """Generation `generation`'s evader pool: the scripted pool, the `join` evaders from
    `join_from` on and the evaders of the generations before it (what its pursuer trains
    against); with `own`, its own evaders too (the pool of its report)."""
    last = generation if own else generation - 1
    return [*config.pool, *config.joined(generation),
            *(model_path(out, g, k) for g in range(1, last + 1) for k in range(config.responders))]


def training_pool(pool: list[str], tracking_map: Any) -> list[str]:
    """The pool as the pursuer trains against it: off the corner game the adversary plays `tangent`
    exactly (`vistrack.policies.adversary`), so its place in the pool (drawn as often) is tangent's
    vectorised form instead of the adversary's scalar loop. Evaluation plays the adversary itself."""
    from vistrack.policies.corner_pursuer import exact_corner

    if exact_corner(tracking_map) is not None:
        return list(pool)
    return ["tangent" if name == "adversary" else name for name in pool]


def train_config(config: PopulationConfig, stage: Stage) -> Any:
    """The `TrainConfig` of one stage: `vistrack train`'s recipe with the role's overrides."""
    from vistrack.baselines.sb3.train_config import TrainConfig, evader_recipe

    if stage.role == "pursuer":
        recipe, hyper = PURSUER_RECIPE, config.pursuer_hyper
        if config.pursuer_warm_start and stage.init_from is None:  # no weights to start from: clone a teacher
            recipe = {**recipe, "warm_start": config.pursuer_warm_start}
        if config.pursuer_residual:  # the network corrects the base's action (starts as the base)
            recipe = {**recipe, "residual": config.pursuer_residual, "residual_scale": config.pursuer_residual_scale}
    else:
        recipe, hyper = (evader_recipe(config.map) if config.evader_recipe == "measured" else {}), config.evader_hyper
        if stage.init_from is not None:  # the weights come from the previous generation's evader
            recipe = {**recipe, "warm_start": None}
    overrides = {k: v for k, v in recipe.items() if k != "hyper"}
    return TrainConfig(role=stage.role, against=stage.against, map=config.map, steps=config.max_steps,  # type: ignore[arg-type]
                       seed=stage.seed, env=dict(config.env), hyper={**recipe.get("hyper", {}), **hyper},
                       n_envs=config.num_envs, eval_every=0, final_eval_episodes=1,
                       checkpoint_every=config.checkpoint_every, name=stage.name, **overrides)


def stages(config: PopulationConfig, out: Path, g: int, tracking_map: Any = None) -> list[Stage]:
    """Generation g's models in training order: the pursuer, then its best-response evaders
    (`tracking_map`: the run's map, for `training_pool`; None: the pool as it is)."""
    prev = g > 1 and config.warm_start
    folder = out / f"gen-{g}"
    pool = evader_pool(config, out, g)
    pool = pool if tracking_map is None else training_pool(pool, tracking_map)
    pursuer = Stage(g, "pursuer", pursuer_name(g), folder / "pursuer", tuple(pool),
                    config.model_seed(g), model_path(out, g - 1) if prev else None)
    evaders = [Stage(g, "evader", evader_name(g, k), folder / f"evader-{k}", (str(pursuer.model),),
                     config.model_seed(g, k), model_path(out, g - 1, k) if prev else None)
               for k in range(config.responders)]
    return [pursuer, *evaders]


def _budget_left(stage: Stage, budget_s: float) -> float:
    """Seconds of the stage's budget left: time up to its newest checkpoint counts as spent."""
    from vistrack.baselines.sb3.callbacks import latest_checkpoint

    path = stage.folder / BUDGET_FILE
    if not path.is_file():
        return budget_s
    saved = read_json(path, "budget file")
    found = latest_checkpoint(stage.folder / "checkpoints")
    spent = float(saved.get("spent_s", 0.0))
    if found is not None:
        spent += max(0.0, found[0].stat().st_mtime - float(saved.get("t0", found[0].stat().st_mtime)))
    return max(1.0, budget_s - spent)


def run_stage(config: PopulationConfig, stage: Stage, *, progress: bool = True) -> dict[str, Any]:
    """Train (or resume, or skip) one stage; returns its training sidecar."""
    from vistrack.baselines.sb3.train import RUN_FILE, train

    if stage.done():
        return json.loads(stage.model.with_suffix(".json").read_text())
    budget = 60.0 * config.minutes(stage.role)
    resume = (stage.folder / RUN_FILE).is_file()
    if stage.folder.exists() and not resume:
        shutil.rmtree(stage.folder)  # stopped before training began: nothing learned was saved
    left = _budget_left(stage, budget) if resume else budget
    stage.folder.mkdir(parents=True, exist_ok=True)
    (stage.folder / BUDGET_FILE).write_text(json.dumps({"budget_s": budget, "spent_s": budget - left,
                                                        "t0": time.time()}) + "\n")
    train(train_config(config, stage), stage.folder, resume=resume, progress=progress, max_seconds=left,
          init_from=stage.init_from, fallback=False)
    return json.loads(stage.model.with_suffix(".json").read_text())


def generation_pairs(config: PopulationConfig, out: Path, g: int) -> list[tuple[str, str]]:
    """The (pursuer, evader) matchups generation g's report needs."""
    evaders = evader_pool(config, out, g, own=True)
    new = [model_path(out, g, k) for k in range(config.responders)]
    learned = [model_path(out, h) for h in range(1, g + 1)]
    pairs = [(model_path(out, g), e) for e in evaders]
    pairs += [(p, e) for p in [*config.analytic, *learned] for e in new]
    if g == 1:
        pairs += [(p, e) for p in config.analytic for e in config.pool]
    if g == config.join_from:  # the analytic pursuers' worst cases count the joined evaders from here on
        pairs += [(p, e) for p in config.analytic for e in config.join]
    return pairs


def summarise(config: PopulationConfig, store: MatchupStore, out: Path, g: int) -> dict[str, Any]:
    """Generation g's worst and best cases (95% intervals) over the pool at the end of g."""
    evaders = evader_pool(config, out, g, own=True)
    me = model_path(out, g)
    worst, rows = worst_case(store, me, evaders)
    analytic = {p: worst_case(store, p, evaders)[0].to_dict() for p in config.analytic}
    new = [model_path(out, g, k) for k in range(config.responders)]
    pursuers = [*config.analytic, *(model_path(out, h) for h in range(1, g + 1))]
    return {
        "generation": g, "pursuer": display_name(me),
        "evader_pool": [display_name(e) for e in evaders],
        "pursuer_worst_case": worst.to_dict(), "pursuer_rows": [r.to_dict() for r in rows],
        "analytic_worst_case": analytic,
        "responders_vs_pursuer": [store.stats(me, e).to_dict() for e in new],
        "evaders_best_case": {display_name(e): best_case(store, e, pursuers).to_dict()
                              for e in [*config.pool, *new]},
        "best_scripted_vs_pursuer": worst_case(store, me, list(config.pool))[0].to_dict(),
    }


def _sidecar(config: PopulationConfig, out: Path, g: int, trained: list[tuple[Stage, dict[str, Any]]],
             summary: dict[str, Any]) -> dict[str, Any]:
    import stable_baselines3
    import torch

    models = []
    for stage, meta in trained:
        models.append({"name": stage.name, "role": stage.role, "model": os.path.relpath(stage.model, out),
                       "seed": stage.seed, "warm_start": None if stage.init_from is None else
                       display_name(stage.init_from), "against": [display_name(a) for a in stage.against],
                       "steps": meta["steps"], "train_seconds": meta["train_seconds"],
                       "n_envs": meta["n_envs"], "vec": meta["vec"],
                       "training_seeds": [stage.seed, stage.seed + int(meta["n_envs"])]})
    seeds = eval_seeds(config)
    return {"generation": g, "config": config.to_dict(), "models": models,
            "budget": {"minutes_per_model": config.minutes_per_model, "pursuer_minutes": config.minutes("pursuer"),
                       "max_steps": config.max_steps},
            "eval_seeds": [seeds[0], len(seeds)], "summary": summary,
            "peak_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
            "versions": {"vistrack": importlib.metadata.version("vistrack"),
                         "stable_baselines3": stable_baselines3.__version__, "torch": torch.__version__},
            "written": time.strftime("%Y-%m-%d %H:%M:%S")}


def check_disjoint(config: PopulationConfig, sidecars: list[dict[str, Any]]) -> None:
    """Raise if an evaluation seed was a seed of any training of the run (a bug, not bad input)."""
    evaluation = set(eval_seeds(config))
    for side in sidecars:
        for m in side["models"]:
            used = training_seeds(m["seed"], int(m["n_envs"]), 1, 1)
            if used & evaluation:
                raise RuntimeError(f"{m['name']}: evaluation seeds {sorted(used & evaluation)[:3]} were training seeds")


def _load_state(config: PopulationConfig, out: Path, resume: bool) -> dict[str, Any]:
    path = out / STATE_FILE
    if not path.is_file():
        if out.exists() and any(out.iterdir()) and not resume:
            raise InputError(f"output folder {str(out)!r} is not empty and holds no {STATE_FILE}; choose another --out")
        return {"config": config.to_dict(), "generations": []}
    if not resume:
        raise InputError(f"{str(out)!r} already holds a population run: pass --resume to continue it "
                         "or choose another --out")
    state = read_json(path, "population state file")
    if not isinstance(state, dict) or not isinstance(state.get("config"), dict):
        raise InputError(f"{str(path)!r} holds no config object; not a population run folder")
    saved = state["config"]
    finished = max((int(s["generation"]) for s in state.get("generations", [])), default=0)
    diff = config.resumable_with(PopulationConfig.from_dict(state["config"]), finished)
    if diff:
        raise InputError(f"--resume: the run in {str(out)!r} was started with other settings "
                         f"({', '.join(f'{k}={saved.get(k)!r}' for k in diff)}); only --generations, the "
                         f"budgets and, for a generation after the {finished} finished, --join/--join-from "
                         "may change")
    return state


def _save_state(out: Path, state: dict[str, Any]) -> None:
    from vistrack.envs.atomic import atomic_write_text

    atomic_write_text(out / STATE_FILE, json.dumps(state, indent=2) + "\n")


def run_population(config: PopulationConfig, out: str | Path, *, resume: bool = False, progress: bool = True,
                   log: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Run (or resume) the loop; returns ``population.json``'s content (config, finished generations).

    Raises:
        InputError: an occupied output folder, a resume with other settings, a bad map or policy.
    """
    from vistrack.baselines.sb3.adapters import live_env_kwargs, use_one_torch_thread
    from vistrack.baselines.sb3.train import env_kwargs
    from vistrack.envs.tracking import TrackingEnv
    from vistrack.policies.registry import make
    from vistrack.policies.starts import sample_starts

    say = log or print
    out = Path(out)
    for name in (*config.pool, *config.join):
        make(name, "evader_0")
    for name in (*config.analytic, *(n for n in (config.pursuer_warm_start, config.pursuer_residual) if n)):
        make(name, "pursuer_0")
    state = _load_state(config, out, resume)
    state["config"] = config.to_dict()
    use_one_torch_thread()
    live = live_env_kwargs(env_kwargs(train_config(config, stages(config, out, 1)[0])))
    seeds = eval_seeds(config)
    starts = sample_starts(live, seeds)
    tmap = TrackingEnv(**live).map  # a bad map is refused here, before anything is written
    out.mkdir(parents=True, exist_ok=True)
    store = MatchupStore(out, seeds)
    finished = {int(s["generation"]) for s in state["generations"]}
    for g in range(1, config.generations + 1):
        if g in finished:
            say(f"[gen {g}/{config.generations}] done (resumed run): skipped")
            continue
        trained = []
        for stage in stages(config, out, g, tmap):
            status = "done, kept" if stage.done() else f"training {config.minutes(stage.role):g} min"
            say(f"[gen {g}/{config.generations}] {stage.name}: {status} against {len(stage.against)} "
                f"opponent(s)")
            trained.append((stage, run_stage(config, stage, progress=progress)))
        played = play_missing(store, generation_pairs(config, out, g), live, seeds, starts, progress=progress,
                              desc=f"gen {g} matchups")
        summary = summarise(config, store, out, g)
        side = _sidecar(config, out, g, trained, summary)
        check_disjoint(config, [side])
        (out / f"gen-{g}" / "generation.json").write_text(json.dumps(side, indent=2) + "\n")
        state["generations"] = [s for s in state["generations"] if int(s["generation"]) != g] + [summary]
        _save_state(out, state)
        w = summary["pursuer_worst_case"]
        say(f"[gen {g}/{config.generations}] {played} matchups played; {summary['pursuer']}'s worst case "
            f"{w['tracking_time']:.2f} s [{w['tracking_time_ci'][0]:.2f}, {w['tracking_time_ci'][1]:.2f}] "
            f"by {w['evader']}; peak RSS {side['peak_rss_mb']} MB")
    return state
