"""The shipped learned policies, registered by name in the policy registry.

Every ``models/NAME.zip`` of this package with its ``models/NAME.json`` sidecar becomes
policy ``NAME`` (kind "learned", role from the sidecar), e.g. ``ppo-evader-corner``. The
``vistrack.policies`` entry point calls `register_shipped` when the registry first loads
its plug-ins; only the small JSON sidecars are read then, the model (and torch) is loaded
when a policy is built. `scripts/train_shipped.py` retrains every shipped model with
`vistrack train` from the specifications in `SHIPPED`.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

from vistrack.baselines.layouts import shipped_layouts, team_layout  # noqa: F401  (re-exported)
from vistrack.policies.base import Policy
from vistrack.policies.registry import register

MODELS_DIR = Path(__file__).with_name("models")


@dataclass(frozen=True)
class ShippedSpec:
    """How one shipped model is trained: the arguments of `vistrack train`.

    Attributes:
        name: the policy name (and model file stem).
        role: "evader" or "pursuer".
        against: opponent policy names (several: a pool).
        map: built-in map name.
        steps: learner steps.
        seed: the run's seed.
        extra: more `vistrack train` arguments, e.g. ("--starts", "finite").
        vec: the VecEnv it trains on ("dummy": SB3's DummyVecEnv, on which the models before the
            recipe were trained; "batch": the batched VecEnv, which the warm start needs).
    """

    name: str
    role: str
    against: tuple[str, ...]
    map: str
    steps: int
    seed: int = 0
    extra: tuple[str, ...] = ()
    vec: str = "dummy"

    def argv(self, out: str | Path) -> list[str]:
        """Command-line arguments of `vistrack train` for this spec, writing into `out`."""
        return ["--role", self.role, "--against", *self.against, "--map", self.map, "--steps", str(self.steps),
                "--seed", str(self.seed), "--out", str(out), "--name", self.name, "--no-progress",
                "--final-eval-episodes", "200", "--vec", self.vec, *self.extra]


# Each trains in at most about 15 minutes on a 2-core machine (`vistrack train`: PPO, action repeat
# 4, observation scaling, shaping; the sidecars hold the measured times and scores). The shipped
# pursuer is trained by `vistrack population` (`POPULATION_SHIPPED` below).
# The field evaders on pillars follow the evader recipe of docs/learning.md (`EVADER_RECIPE`): a warm
# start by behaviour cloning of to-corner (32,768 decisions, 30 epochs) on the batched VecEnv
# (64 worlds), a [128, 128] network, then PPO for `steps` decisions (a step budget, not a time
# budget, so that a retraining is the same model); each took 72-77 s on the 2-core machine at
# load ~2 (the sidecars hold the measured times). The greedy evader follows the same recipe with
# 327,680 PPO decisions (`scripts/train_shipped.py --keep-better` ships it only if it beats the
# model before on the same 200 held-out episodes; with 98,304 decisions it escaped 87.5%, the
# older model, 200k decisions of `vistrack train`'s defaults, 95%).
_RECIPE = ("--warm-start", "to-corner", "--warm-start-decisions", "32768", "--warm-start-epochs", "30",
           "--hyper", 'policy_kwargs={"net_arch": [128, 128]}', "--eval-every", "32768", "--eval-episodes", "50")
# The corner evader follows the recipe on the corner map (`evader_recipe("corner")`): a warm start
# by behaviour cloning of the adversary (the strongest script there), sight-line features, then PPO
# for `steps` decisions against the vectorised corner pursuer on finite-T* starts (~12 minutes on
# the 2-core machine at load ~5; the sidecar holds the measured time).
_CORNER = ("--starts", "finite", "--warm-start", "adversary", "--warm-start-decisions", "32768",
           "--warm-start-epochs", "30", "--obs-sightline", "--hyper", 'policy_kwargs={"net_arch": [128, 128]}',
           "--eval-every", "131072", "--eval-episodes", "50")
# The corner evader in the theory's own setting (#12's corner goal at radius 0.01 m, point-like agents,
# where T* is defined): trained at that radius (the sidecar's env records it), warm-started by the
# per-start oracle over tangent and the adversary (on each training start the one that escapes sooner,
# vistrack.baselines.sb3.warm_start_oracle) with two DAgger rounds, a decision every env step, then PPO
# with keep-best on the training-evaluation seeds; the seed (1000 on) keeps its worlds off the goal's
# stress seeds 0-299. ~10 minutes on the 2-core machine at load ~2 (docs/learning.md).
_CORNER_POINT = ("--radius", "0.01", "--starts", "finite", "--warm-start", "tangent,adversary",
                 "--warm-start-decisions", "65536", "--warm-start-epochs", "30", "--warm-start-dagger", "2",
                 "--obs-sightline", "--action-repeat", "1",
                 "--hyper", 'policy_kwargs={"net_arch": [128, 128], "log_std_init": -1.0}', "gamma=0.9975",
                 "--keep-best", "--eval-every", "65536", "--eval-episodes", "100")
SHIPPED: tuple[ShippedSpec, ...] = (
    ShippedSpec("ppo-evader-corner", "evader", ("corner",), "corner", 786_432, extra=_CORNER, vec="batch"),
    ShippedSpec("ppo-evader-corner-point", "evader", ("corner",), "corner", 196_608, seed=1000, extra=_CORNER_POINT,
                vec="batch"),
    ShippedSpec("ppo-evader-greedy", "evader", ("greedy",), "pillars", 327_680, extra=_RECIPE, vec="batch"),
    ShippedSpec("ppo-evader-field-distance", "evader", ("field-distance",), "pillars", 98_304, extra=_RECIPE,
                vec="batch"),
    ShippedSpec("ppo-evader-field-time", "evader", ("field-time",), "pillars", 98_304, extra=_RECIPE, vec="batch"),
    # The team evader (issue #14): evader_0 of pillars 2 x 1 against two coordinated team-field-time
    # pursuers (it observes the 2 x 1 layout, 39 values, and plays only that setting); the evader
    # recipe with the team's strongest script, team-split, as the warm start's teacher; 457 s on the
    # 2-core machine at load ~4 (docs/teams.md).
    ShippedSpec("ppo-evader-team-field-time", "evader", ("team-field-time",), "pillars", 98_304,
                extra=("--env", "n_pursuers=2", "--warm-start", "team-split", *_RECIPE[2:]), vec="batch"),
)
"""The shipped models and how `scripts/train_shipped.py` retrains them."""


@dataclass(frozen=True)
class PopulationSpec:
    """A shipped pursuer trained by `vistrack population` (iterated best response): the final
    generation's pursuer of the run, shipped as `name` (pattern ``ppo-pursuer-<pool>``).

    Attributes:
        name: the policy name (and model file stem).
        map: built-in map name.
        generations: generations of the run.
        minutes_per_model: the wall-time training budget of every evader of the run.
        pursuer_minutes: the wall-time training budget of every pursuer of the run.
        episodes: held-out episodes per matchup of the run's report.
        seed: the run's seed.
        evader_recipe: the run's ``--evader-recipe``.
        pool: the run's ``--pool`` (generation 0's evaders; None: `vistrack population`'s default).
        pursuer_warm_start: the run's ``--pursuer-warm-start`` (the first pursuer's teacher), if any.
        pursuer_residual: the run's ``--pursuer-residual`` (the base policy its pursuers correct), if any.
        pursuer_residual_scale: the run's ``--pursuer-residual-scale``.
    """

    name: str
    map: str
    generations: int
    minutes_per_model: float
    pursuer_minutes: float
    episodes: int = 100
    seed: int = 0
    evader_recipe: str = "defaults"
    role: str = "pursuer"
    pool: tuple[str, ...] | None = None
    pursuer_warm_start: str | None = None
    pursuer_residual: str | None = None
    pursuer_residual_scale: float = 0.5

    def argv(self, out: str | Path) -> list[str]:
        """Command-line arguments of `vistrack population` for this spec, writing into `out`."""
        return ["--map", self.map, "--generations", str(self.generations), "--minutes-per-model",
                f"{self.minutes_per_model:g}", "--pursuer-minutes", f"{self.pursuer_minutes:g}",
                "--episodes", str(self.episodes), "--seed", str(self.seed), "--evader-recipe", self.evader_recipe,
                *(["--pool", *self.pool] if self.pool else []),
                *(["--pursuer-warm-start", self.pursuer_warm_start] if self.pursuer_warm_start else []),
                *(["--pursuer-residual", self.pursuer_residual, "--pursuer-residual-scale",
                   f"{self.pursuer_residual_scale:g}"] if self.pursuer_residual else []),
                "--out", str(out), "--no-progress"]

    def model(self, out: str | Path) -> Path:
        """The run's final pursuer (the model that is shipped)."""
        g = self.generations
        return Path(out) / f"gen-{g}" / "pursuer" / f"ppo-pursuer-gen{g}.zip"


# The shipped pursuer: the last of 3 generations of `vistrack population` on pillars (pool: tangent,
# to-corner, waypoints (the adversary plays tangent exactly off the corner game), then one
# best-response evader per generation with the evader recipe), 5 minutes of wall time per pursuer
# (generation 1's includes its behaviour cloning of field-time, ~80 s) and 3 per evader on the
# 2-core machine at load ~4-6: a time budget, so the steps reached depend on the load and a
# retrained model is the same recipe, not the same weights (the shipped one reached 363,968
# decisions in its 300 s; the run, 29 minutes in all). It replaced ppo-pursuer-scripted (600k
# decisions against random, to-corner, waypoints), whose worst case over the same evaders on the
# same 200 held-out starts was lower (docs/population.md).
POPULATION_SHIPPED: tuple[PopulationSpec, ...] = (
    PopulationSpec("ppo-pursuer-population", "pillars", 3, 3.0, 5.0, episodes=200, evader_recipe="measured",
                   pool=("tangent", "to-corner", "waypoints"), pursuer_warm_start="field-time"),
    # The office pursuer (docs/population.md, run E): 3 generations on office with residual pursuers
    # on field-time (each plays field-time's action plus a learned correction of at most 0.5 per axis,
    # vistrack.baselines.sb3.residual; no cloning), 6 minutes of wall time per pursuer and 4 per evader
    # at load 5-11 on the 2-core machine (the shipped one reached 168,896 decisions in its 360 s; the
    # run, 56 minutes in all, ~20 of them evaluation on 400 held-out starts). A per-map model: trained
    # and measured on office only. Over every evader at hand on 1,000 held-out starts its worst case is
    # above field-time's, which counts field-time's own best response (intervals separated).
    PopulationSpec("ppo-pursuer-population-office", "office", 3, 4.0, 6.0, episodes=400, evader_recipe="measured",
                   pool=("tangent", "to-corner", "waypoints"), pursuer_residual="field-time",
                   pursuer_residual_scale=0.5),
)
"""The shipped models trained by `vistrack population`, retrained by `scripts/train_shipped.py`."""


def shipped_models() -> list[tuple[Path, dict[str, Any]]]:
    """(model path, sidecar) of every shipped model, sorted by name."""
    found = []
    for meta_path in sorted(MODELS_DIR.glob("*.json")):
        model = meta_path.with_suffix(".zip")
        if model.is_file():
            found.append((model, json.loads(meta_path.read_text())))
    return found


def describe(meta: dict[str, Any]) -> str:
    """One line for `vistrack policies`: algorithm, opponents, map, steps and evaluation (for a
    population pursuer: its worst case over the run's final pool, `annotate_population_model`)."""
    evaluation = meta.get("eval") or {}
    score = evaluation.get("win_rate")
    population = meta.get("population")
    against = "/".join(Path(o).stem if o.endswith(".zip") else o for o in meta.get("opponents", []))
    text = f"{meta['algo'].upper()} {meta['role']} vs {against} on {meta.get('map')}, {meta.get('steps')} steps"
    if population:
        w = population["worst_case"]
        text += (f" (generation {population['generations']} of vistrack population), worst case "
                 f"{w['tracking_time']:.1f} s over {population['pool']} evaders ({w['episodes']} held-out episodes)")
    elif score is not None:
        text += f", wins {100 * score:.0f}% of {evaluation.get('episodes')} eval episodes"
    return text


def annotate_population_model(target: str | Path, run_dir: str | Path) -> None:
    """Add the population run's verdict to an exported pursuer's sidecar (``population``: the
    generations, the final pool's size and the final worst case from the run's ``report.json``)."""
    from vistrack.baselines.sb3.adapters import sidecar_path

    report = json.loads((Path(run_dir) / "report.json").read_text())
    side = sidecar_path(Path(target))
    meta = json.loads(side.read_text())
    meta["population"] = {"generations": len(report["generations"]), "map": report["map"],
                          "pool": len(report["generations"][-1]["evader_pool"]),
                          "worst_case": report["final_worst_case"], "goal": report["goal"]}
    side.write_text(json.dumps(meta, indent=2, sort_keys=True) + "\n")


def _build(path: Path, agent: str, **kwargs: Any) -> Policy:
    from vistrack.baselines.sb3.adapters import load_policy

    return load_policy(path, agent, **kwargs)


def register_shipped() -> None:
    """The ``vistrack.policies`` entry point: register every shipped model by name."""
    for path, meta in shipped_models():
        register(path.stem, meta["role"], partial(_build, path), describe(meta), kind="learned")


def export_model(result_path: str | Path, dest_dir: str | Path, name: str | None = None) -> Path:
    """Copy a trained model and its sidecar into `dest_dir` (e.g. the shipped models folder),
    as `name` if given (the sidecar's ``name`` rewritten to it)."""
    import shutil

    from vistrack.baselines.sb3.adapters import sidecar_path

    src = Path(result_path)
    dest = Path(dest_dir)
    dest.mkdir(parents=True, exist_ok=True)
    target = dest / (f"{name}.zip" if name else src.name)
    shutil.copy2(src, target)
    if name is None:
        shutil.copy2(sidecar_path(src), sidecar_path(target))
    else:
        meta = json.loads(sidecar_path(src).read_text())
        sidecar_path(target).write_text(json.dumps({**meta, "name": name, "trained_as": meta.get("name")},
                                                   indent=2, sort_keys=True) + "\n")
    return target
