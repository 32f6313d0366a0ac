"""`TrainConfig`: one training run of `vistrack train`, validated by pydantic, and the
algorithms' default hyperparameters. The game is a `vistrack.envs.params.GameParams`; the
`vistrack train` flags are generated from these fields (tyro), so each default is written here.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import field
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BeforeValidator, Field
from pydantic.dataclasses import dataclass as pydantic_dataclass
from tyro.conf import arg as tyro_arg

from vistrack.baselines.options import KeyValues
from vistrack.envs.errors import InputError
from vistrack.envs.params import GAME_FIELDS, STRICT, Count, GameParams, PositiveCount, PositiveFloat


def _legacy_vec(value: Any) -> Any:
    """Configs saved before the sharded VecEnv was removed ("auto", "sharded") ran bit-identically on "dummy"."""
    return "dummy" if value in ("auto", "sharded") else value


def _names(value: Any) -> Any:
    """Opponent names: one string, or several (each may be comma-separated), as a tuple."""
    items = [value] if isinstance(value, str) else value
    if isinstance(items, list | tuple):
        return tuple(name for item in items for name in str(item).split(",") if name)
    return value


@pydantic_dataclass(frozen=True, config=STRICT)
class TrainConfig:
    """One training run (everything but the output folder and the resume flag).

    Attributes:
        role: the learner's role, "evader" or "pursuer".
        against: opponent policy names or model paths (a pool when several).
        map: built-in map name or path to a JSON map file.
        algo: "ppo" or "sac".
        steps: total environment steps.
        seed: the run's seed.
        game: the game (`GameParams`: v_p, v_e, dt, radius, max_cycles).
        env: more `TrackingEnv` arguments as KEY=VALUE (n_rays, n_corners, map_params, ...; game
            fields given here are moved into `game`).
        hyper: algorithm constructor arguments overriding `DEFAULT_HYPER`.
        n_envs: number of vectorised envs (worlds); the flag is ``--num-envs`` (or ``--n-envs``).
            None (default): `DEFAULT_NUM_ENVS` of the `vec` (batch: 64, dummy and subproc: 8;
            `scripts/bench_train.py` measured them).
        vec: "batch" (default: `vistrack.baselines.make_vec_env`, every world in one
            `BatchTrackingEnv` with batched opponents; an opponent without a vectorised batched
            form sends the run to "dummy", which the sidecar's ``vec`` records), "dummy" (SB3's
            DummyVecEnv of scalar single-agent views in the learner's process) or "subproc"
            (SB3's SubprocVecEnv, one process per env). "dummy" and "subproc" give bit-identical
            runs; "batch" plays the same game (tested world by world) from other random
            starts. Configs saved with the removed "auto" or "sharded" read as "dummy".
        eval_every: steps between evaluations (0: only the final one).
        eval_episodes: episodes per opponent in a periodic evaluation.
        final_eval_episodes: episodes per opponent in the final evaluation (the sidecar's score).
        checkpoint_every: steps between checkpoints (0: only the final one).
        name: the saved model's name (default "<algo>-<role>-<map>").
        action_repeat: env steps per learner decision (`ActionRepeat`); `steps` counts decisions.
        action_gain: the learner's actions times this (`ActionGain`; pair it with the policy's
            ``log_std_init = -ln(gain)``).
        starts: "env" (the env's random starts) or "finite" (corner map only: starts with finite
            T*, `FiniteStarts`), for training and evaluation alike.
        horizon: if > 0, training episodes are truncated after this many env steps (a time
            limit that SB3 bootstraps through, so the objective stays the full game's; the
            learner just sees more episode starts). Evaluation always plays full episodes.
        shaping: weight of `OcclusionShaping` in reward units per m: positive rewards an evader
            for bringing the sight line to an obstacle corner, negative a pursuer for keeping it
            clear, 0 trains on the env's reward only; None (default) is +1 for evaders and -1
            for pursuers. Logged episode returns stay the env's own.
        shaping_distance: `OcclusionShaping`'s distance weight per m (rewards closing in when
            > 0); None (default) is 0 for evaders and 1 for pursuers.
        obs_scale: put `vistrack.baselines.sb3.features.ScaledObs` in front of the MLP (relative
            positions in units of L / 5 instead of L).
        obs_directions: with `obs_scale`, also feed the MLP the unit vector toward each
            opponent; None (default) is True for pursuers, False for evaders.
        obs_sightline: with `obs_scale`, also feed the MLP where the sight line lies relative to
            each listed obstacle vertex (`vistrack.baselines.sb3.features.sightline_features`);
            off by default (docs/learning.md measures it; `EVADER_RECIPE` says where it is used).
        warm_start: a teacher policy of the learner's role (e.g. "to-corner"): before learning,
            the model is fitted to it by behaviour cloning on the training worlds
            (`vistrack.baselines.sb3.warm_start`; batched VecEnv only, kept even where an opponent
            has no vectorised form, which then runs in its scalar-loop fallback); None: no warm start.
            Several names separated by commas (an evader's, e.g. "tangent,adversary"): the per-start
            oracle over them, cloning on each training start the teacher that escapes from it soonest
            (`vistrack.baselines.sb3.warm_start_oracle`).
        warm_start_decisions: learner decisions the teacher plays for the warm start.
        warm_start_epochs: regression epochs over them.
        warm_start_dagger: DAgger rounds after the first fit (`vistrack.baselines.sb3.warm_start`):
            the clone plays `warm_start_decisions` more decisions, the teacher labels the states it
            reaches, and the model is refitted on all the data; 0 (default): plain cloning.
        curriculum_t_star: ``starts="finite"`` on the batched VecEnv only: a curriculum over the
            starts (`vistrack.baselines.sb3.callbacks.TStarCurriculum`): learning begins with the
            starts whose T* is at most this many seconds, and the cap grows linearly to the map's
            largest finite T* over `curriculum_steps` decisions; None (default): no curriculum.
        curriculum_steps: decisions until the curriculum's cap is lifted.
        shaping_terminal: the shaping potential after a terminating step: "zero" (Ng et al.'s
            convention, the shaping sums to -Phi(s0) and leaves the optimal policies unchanged)
            or "keep" (Phi of the final state: a pursuer's -distance_weight * |p - e| at the
            moment LOS breaks is then charged, instead of the "zero" convention's refund of the
            distance it lost LOS at). None (default) is "zero" for evaders, "keep" for pursuers.
        residual: a policy of the learner's role (e.g. "field-time" for a pursuer) whose action the
            learner corrects: the played action is the base's plus `residual_scale` times the
            learner's output, back into the unit disc (`vistrack.baselines.sb3.residual`; batched
            VecEnv only; excludes `warm_start`). None (default): the learner's action is played.
        residual_scale: the bound of a residual learner's correction per axis (full speed = 1).
        keep_best: keep the best model the periodic evaluations saw (`eval_every` > 0; with a warm
            start the clone's own evaluation at step 0 is a candidate) instead of the last one:
            `vistrack.baselines.sb3.callbacks.KeepBest`, by the learner's win rate on the
            evaluation seeds (1,000,000 on, never a held-out seed); the sidecar's ``selected``
            names the step kept. A short budget can then never end below its warm start's clone.
    """

    role: Literal["evader", "pursuer"]
    against: Annotated[tuple[str, ...], BeforeValidator(_names), Field(min_length=1)]
    map: str = "corner"
    algo: Literal["ppo", "sac"] = "ppo"
    steps: PositiveCount = 100_000
    seed: Count = 0
    game: Annotated[GameParams, tyro_arg(name="")] = GameParams()
    env: KeyValues = field(default_factory=dict)
    hyper: KeyValues = field(default_factory=dict)
    n_envs: Annotated[PositiveCount | None, tyro_arg(aliases=("--num-envs",))] = None
    vec: Annotated[Literal["batch", "dummy", "subproc"], BeforeValidator(_legacy_vec)] = "batch"
    eval_every: Count = 20_000
    eval_episodes: PositiveCount = 20
    final_eval_episodes: PositiveCount = 100
    checkpoint_every: Count = 20_000
    name: str | None = None
    action_repeat: PositiveCount = 4
    starts: Literal["env", "finite"] = "env"
    horizon: Count = 0
    shaping: float | None = None
    action_gain: PositiveFloat = 1.0
    shaping_distance: float | None = None
    obs_scale: bool = True
    obs_directions: bool | None = None
    shaping_terminal: Literal["zero", "keep"] | None = None
    obs_sightline: bool = False
    warm_start: str | None = None
    warm_start_decisions: PositiveCount = 32_768
    warm_start_epochs: PositiveCount = 30
    warm_start_dagger: Count = 0
    curriculum_t_star: PositiveFloat | None = None
    curriculum_steps: PositiveCount = 200_000
    residual: str | None = None
    residual_scale: PositiveFloat = 0.5
    keep_best: bool = False

    def __post_init__(self) -> None:
        if "map" in self.env:
            raise InputError("env: give the map as TrainConfig.map, not env['map']")
        game = {k: self.env[k] for k in GAME_FIELDS if k in self.env}
        if game:  # game fields given as env arguments (older configs): they belong to `game`
            object.__setattr__(self, "game", dataclasses.replace(self.game, **game))
            object.__setattr__(self, "env", {k: v for k, v in self.env.items() if k not in game})
        if self.curriculum_t_star is not None and (self.starts != "finite" or self.vec != "batch"):
            raise InputError("curriculum_t_star: a curriculum over finite-T* starts needs starts='finite' and "
                             f"vec='batch', got starts={self.starts!r}, vec={self.vec!r}")
        if self.residual is not None and (self.vec != "batch" or self.warm_start is not None):
            raise InputError(f"residual: a residual learner needs vec='batch' and no warm_start, got "
                             f"vec={self.vec!r}, warm_start={self.warm_start!r}")
        if self.keep_best and not self.eval_every:
            raise InputError("keep_best: choosing the best model needs periodic evaluations, got eval_every=0")
        if self.n_envs is None:
            object.__setattr__(self, "n_envs", DEFAULT_NUM_ENVS[self.vec])
        for name, evader, pursuer in (("shaping", 1.0, -1.0), ("shaping_distance", 0.0, 1.0),
                                      ("obs_directions", False, True), ("shaping_terminal", "zero", "keep")):
            if getattr(self, name) is None:  # the role's default
                object.__setattr__(self, name, evader if self.role == "evader" else pursuer)

    @property
    def agent(self) -> str:
        return f"{self.role}_0"

    @property
    def model_name(self) -> str:
        return self.name or f"{self.algo}-{self.role}-{Path(self.map).stem}"

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["against"] = list(self.against)
        return d

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> TrainConfig:
        """The inverse of `to_dict` (also reads configs saved before `game` existed)."""
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise InputError(f"unknown training config keys {unknown}")
        game = data.get("game", {})
        return cls(**{**data, "against": tuple(data["against"]),
                      "game": game if isinstance(game, GameParams) else GameParams(**game)})


DEFAULT_NUM_ENVS = {"batch": 64, "dummy": 8, "subproc": 8}
"""The number of envs per VecEnv kind when `TrainConfig.n_envs` is not given (`scripts/bench_train.py`)."""

# Small networks (a few hundred KB saved) and settings that learn this game in minutes on 2 cores.
DEFAULT_HYPER: dict[str, dict[str, Any]] = {
    "ppo": {"n_steps": 128, "batch_size": 256, "n_epochs": 10, "learning_rate": 3e-4, "gamma": 0.99,
            "gae_lambda": 0.95, "ent_coef": 0.0, "policy_kwargs": {"net_arch": [64, 64]}},
    "sac": {"learning_starts": 1_000, "batch_size": 256, "buffer_size": 200_000, "learning_rate": 3e-4,
            "gamma": 0.99, "train_freq": 1, "gradient_steps": 1, "policy_kwargs": {"net_arch": [64, 64]}},
}


EVADER_RECIPE: dict[str, Any] = {
    "hyper": {"policy_kwargs": {"net_arch": [128, 128]}},
    "warm_start_decisions": 32_768,
    "warm_start_epochs": 30,
}
"""`TrainConfig` fields of the measured evader recipe (docs/learning.md), on top of the defaults,
with ``warm_start`` set to the strongest script of the map (`default_teacher`; `evader_recipe` has both):
what `vistrack exploit` and the shipped evaders train with. Against `field-time` on `pillars`, 4
minutes of learning on the shared 2-core machine: 82% [69, 90] escapes on 50 fixed evaluation
seeds, where the defaults alone reach 54% [40, 67] and `to-corner` escapes 58%."""


CORNER_RECIPE: dict[str, Any] = {"obs_sightline": True}
"""What the recipe adds on the corner map: the sight-line features (where the sight line lies
relative to the corner). Against the corner pursuer, 4 minutes each, warm-started from the
adversary: 195 of the 300 finite-T* stress starts escaped with them, 181 without (docs/learning.md)."""


def default_teacher(map_name: str) -> str:
    """The recipe's warm-start teacher: the strongest scripted attacker in the measured tables,
    the adversary on the corner map (219 of the 300 finite-T* stress starts against the corner
    pursuer, `tangent` 157), `to-corner` elsewhere."""
    return "adversary" if Path(map_name).stem == "corner" else "to-corner"


def evader_recipe(map_name: str) -> dict[str, Any]:
    """`TrainConfig` fields of the evader recipe on `map_name` (`EVADER_RECIPE`, its teacher, and on
    the corner map `CORNER_RECIPE`):
    ``TrainConfig(role="evader", against=..., map=map_name, **evader_recipe(map_name))``."""
    extra = CORNER_RECIPE if Path(map_name).stem == "corner" else {}
    return {**EVADER_RECIPE, "hyper": dict(EVADER_RECIPE["hyper"]), **extra, "warm_start": default_teacher(map_name)}


def hyperparameters(config: TrainConfig) -> dict[str, Any]:
    """`DEFAULT_HYPER` of the algorithm updated with the run's `hyper`."""
    return {**DEFAULT_HYPER[config.algo], **config.hyper}
