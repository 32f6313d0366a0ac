"""`PopulationConfig`: one run of `vistrack population` (iterated best response), validated by pydantic.

The `vistrack population` flags are generated from these fields (tyro), so every default is
written here once. The learners' recipes are `vistrack train`'s (`TrainConfig`) with the
overrides in `PURSUER_RECIPE` / `EVADER_RECIPE` and the run's `pursuer_hyper` / `evader_hyper`.

Seeds (all derived from `seed`, recorded in every generation's sidecar):

* training: the pursuer of generation g (1-based) trains with model seed ``seed + 1000 g``, the
  k-th best-response evader of generation g with ``seed + 1000 g + 1 + k``; a model seeded s
  resets its worlds with the integer seeds ``s .. s + num_envs - 1`` (later episodes come from
  those worlds' own streams), and `vistrack train`'s own evaluations use seeds from 1,000,000 and
  2,000,000;
* evaluation: the paired held-out starts of every matchup are seeds ``EVAL_BASE ..
  EVAL_BASE + episodes - 1`` (4,000,000 on: never a training seed; `training_seeds` and the tests
  check that the sets are disjoint).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Annotated, Any, Literal

from pydantic import BeforeValidator, Field
from pydantic.dataclasses import dataclass as pydantic_dataclass

from vistrack.baselines.options import KeyValues
from vistrack.baselines.sb3.train_config import _names
from vistrack.envs.errors import InputError
from vistrack.envs.params import STRICT, Count, PositiveCount, PositiveFloat

EVAL_BASE = 4_000_000
"""First seed of the held-out evaluation starts (`vistrack exploit` uses 3,000,000 on)."""
SEED_STRIDE = 1000
"""Model seeds of generation g start at ``seed + SEED_STRIDE * g``."""
SCRIPTED_POOL = ("tangent", "to-corner", "waypoints", "adversary")
"""Generation 0's evader pool."""
ANALYTIC_PURSUERS = ("corner", "field-distance", "field-time")
"""The analytic pursuers the learned ones are compared with, on the same paired starts."""

# The shipped pursuer's recipe (baselines/sb3/shipped.py): paid 3 per m of closing in, no
# clearance shaping, a smaller initial exploration noise (std 0.5), and a PPO update every 16
# decisions of each world (1,024 decisions per update on the 64 batched worlds): with
# `vistrack train`'s 128 (8,192 per update) a pursuer, at a few hundred to a thousand decisions
# per second, got ~35 updates in 8 minutes and its worst case over learned evaders stayed flat
# at ~4.4 s; with 16 it reached ~7.6 s in 150k decisions (docs/population.md, learning curves).
PURSUER_RECIPE: dict[str, Any] = {"shaping": 0.0, "shaping_distance": 3.0,
                                  "hyper": {"n_steps": 16,
                                            "policy_kwargs": {"net_arch": [64, 64], "log_std_init": -0.7}}}
EVADER_RECIPES = ("measured", "defaults")
"""The best-response evaders' recipe: "measured" (`vistrack.baselines.sb3.train_config.evader_recipe`,
docs/learning.md: [128, 128] and a behaviour-cloning warm start from the map's strongest script, for
the evaders trained from scratch) or "defaults" (`vistrack train`'s evader defaults)."""


@pydantic_dataclass(frozen=True, config=STRICT)
class PopulationConfig:
    """One iterated-best-response run (everything but the output folder and the resume flag).

    Attributes:
        map: built-in map name or JSON map file.
        generations: generations to train (each: a pursuer against the pool, then best-response
            evaders against it). A resumed run may be given more generations than it has.
        minutes_per_model: wall-time training budget of every model, in minutes.
        pursuer_minutes: the pursuers' budget instead (None: `minutes_per_model`); a pursuer's
            decision costs its scripted opponents' (field-like evaders), an evader's only a
            learned pursuer's forward pass, so at equal minutes a pursuer sees several times less
            experience (6.6x in docs/population.md's run A).
        responders: best-response evaders trained per generation (distinct seeds).
        pool: generation 0's evader pool (registry names or model paths).
        analytic: the pursuers the learned ones are compared with.
        episodes: held-out episodes per matchup (the same paired starts for every matchup).
        seed: the run's seed (see the module docstring for the seeds derived from it).
        num_envs: batched worlds of every training (default: `vistrack train`'s).
        warm_start: each generation's pursuer starts from the previous one's weights, each
            best-response evader from the previous generation's (the first ones train from scratch).
        max_steps: a step cap per model (the time budget usually ends training first).
        checkpoint_every: steps between checkpoints (an interrupted training resumes from the last).
        pursuer_hyper: PPO arguments of the pursuers over `PURSUER_RECIPE`'s.
        pursuer_warm_start: a pursuer policy (e.g. "field-time") that the pursuers trained from
            scratch (generation 1's; every one with ``--no-warm-start``) first clone by behaviour
            cloning (`TrainConfig.warm_start`: the teacher plays the training worlds against the
            pool); None: from random weights.
        evader_recipe: "measured" (default: the evader recipe of docs/learning.md; an evader
            warm-started from the previous generation's skips its behaviour cloning) or "defaults"
            (`vistrack train`'s evader defaults; the shipped pursuer's run used them).
        pursuer_residual: a pursuer policy (e.g. "field-time") that every learned pursuer of the run
            corrects instead of acting on its own (`TrainConfig.residual`: the played action is
            the base's plus `pursuer_residual_scale` times the network's output, back into the
            unit disc; `vistrack.baselines.sb3.residual`). Excludes `pursuer_warm_start` (a
            residual pursuer starts as its base). None: the pursuers act on their own.
        pursuer_residual_scale: the bound of the residual pursuers' correction per axis.
        evader_hyper: PPO arguments of the evaders over the recipe's.
        env: more `TrackingEnv` arguments (KEY=VALUE), for training and evaluation alike.
        join: evaders (registry names or model paths, e.g. best responses trained against other
            pursuers) that join the pool from generation `join_from` on: that generation's pursuer
            and every later one train against them, its report and every later one count them.
            A resumed run may add them for generations it has not started.
        join_from: the first generation whose pool holds `join`.
    """

    map: str = "pillars"
    generations: PositiveCount = 3
    minutes_per_model: PositiveFloat = 4.0
    pursuer_minutes: PositiveFloat | None = None
    responders: PositiveCount = 1
    pool: Annotated[tuple[str, ...], BeforeValidator(_names), Field(min_length=1)] = SCRIPTED_POOL
    analytic: Annotated[tuple[str, ...], BeforeValidator(_names)] = ANALYTIC_PURSUERS
    episodes: PositiveCount = 60
    seed: Count = 0
    num_envs: PositiveCount | None = None
    warm_start: bool = True
    max_steps: PositiveCount = 20_000_000
    checkpoint_every: Count = 20_000
    pursuer_hyper: KeyValues = dataclasses.field(default_factory=dict)
    pursuer_warm_start: str | None = None
    evader_recipe: Literal["measured", "defaults"] = "measured"
    evader_hyper: KeyValues = dataclasses.field(default_factory=dict)
    env: KeyValues = dataclasses.field(default_factory=dict)
    pursuer_residual: str | None = None
    pursuer_residual_scale: PositiveFloat = 0.5
    join: Annotated[tuple[str, ...], BeforeValidator(_names)] = ()
    join_from: PositiveCount | None = None

    def __post_init__(self) -> None:
        if bool(self.join) != (self.join_from is not None):
            raise InputError(f"--join {list(self.join)} and --join-from {self.join_from}: give both or neither")
        if self.join_from is not None and self.join_from > self.generations:
            raise InputError(f"--join-from {self.join_from}: after the run's last generation ({self.generations})")
        if self.pursuer_residual is not None and self.pursuer_warm_start is not None:
            raise InputError(f"--pursuer-residual {self.pursuer_residual} excludes --pursuer-warm-start "
                             f"{self.pursuer_warm_start}: a residual pursuer starts as its base")
        if "map" in self.env:
            raise InputError("env: give the map as --map, not env['map']")
        if self.seed + SEED_STRIDE * (self.generations + 1) + self.responders + 1 + 4096 >= 1_000_000:
            raise InputError(f"--seed {self.seed}: training seeds would reach 1,000,000 (training evaluations)")

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["pool"], d["analytic"], d["join"] = list(self.pool), list(self.analytic), list(self.join)
        return d

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> PopulationConfig:
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise InputError(f"unknown population config keys {unknown}")
        return cls(**{**data, "pool": tuple(data.get("pool", SCRIPTED_POOL)),
                      "analytic": tuple(data.get("analytic", ANALYTIC_PURSUERS)),
                      "join": tuple(data.get("join", ()))})

    def resumable_with(self, other: PopulationConfig, finished: int = 0) -> list[str]:
        """The fields that differ from `other` (the run's saved config, `finished` generations done)
        and may not: a resume may add generations, change the budgets (`minutes_per_model`,
        `pursuer_minutes`: the models not trained yet get them, an interrupted one what is left of
        them) and, in a run that had none, add `join` evaders from a generation not started yet."""
        mine, theirs = self.to_dict(), other.to_dict()
        free = {"generations", "minutes_per_model", "pursuer_minutes"}
        if not other.join and (self.join_from or 0) > finished:
            free |= {"join", "join_from"}
        return [k for k in mine if k not in free and mine[k] != theirs.get(k)]

    def joined(self, generation: int) -> tuple[str, ...]:
        """The `join` evaders in generation `generation`'s pool."""
        return self.join if self.join_from is not None and generation >= self.join_from else ()

    def minutes(self, role: str) -> float:
        """The training budget of a model of `role`, in minutes."""
        return float(self.pursuer_minutes or self.minutes_per_model) if role == "pursuer" else \
            float(self.minutes_per_model)

    def model_seed(self, generation: int, responder: int | None = None) -> int:
        """Model seed of generation `generation`'s pursuer (`responder` None) or k-th evader."""
        base = self.seed + SEED_STRIDE * generation
        return base if responder is None else base + 1 + responder


def eval_seeds(config: PopulationConfig) -> list[int]:
    """The held-out evaluation seeds (paired starts of every matchup)."""
    return list(range(EVAL_BASE, EVAL_BASE + config.episodes))


def training_seeds(model_seed: int, num_envs: int, eval_episodes: int, final_eval_episodes: int) -> set[int]:
    """Every integer seed a `vistrack train` run with this model seed resets an env or an evaluation with."""
    seeds = set(range(model_seed, model_seed + num_envs))
    seeds |= set(range(1_000_000, 1_000_000 + eval_episodes))
    seeds |= set(range(2_000_000, 2_000_000 + final_eval_episodes))
    return seeds
