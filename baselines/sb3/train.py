"""Train an evader or a pursuer with stable-baselines3 (PPO or SAC) against fixed opponents.

The learner plays one side of the tracking game through the Gymnasium single-agent views
(`vistrack.baselines.sb3.single_agent`: ``EvaderEnv`` learns the evader against pursuer
policies, ``PursuerEnv`` the pursuer against evader policies); a pool of several opponents
is sampled per episode by the view. Everything else is the `vistrack train` command:

* vectorised envs (`vec`): ``"batch"`` (default: `vistrack.baselines.make_vec_env`, the worlds
  of one `BatchTrackingEnv` with batched opponents, used when every opponent has a vectorised
  batched form), SB3's own ``DummyVecEnv`` (all scalar envs in the learner's process; also the
  fallback of "batch") or ``SubprocVecEnv`` (one process per env); `scripts/bench_train.py`
  compares them. torch runs with one thread in the learner and in every worker (its default
  thread pool stalls a 2-core machine);
* seeds: the model seed seeds python, numpy, torch, the action space and env ``i`` with
  ``seed + i``; the same config and seed give the same model (same machine type and library
  versions), with "dummy" and "subproc" alike; "batch" draws its worlds' starts and opponents
  from the same per-world seeds through the batched engine's streams, so it learns from other
  episodes than "dummy";
* the learner's wrappers (`vistrack.baselines.sb3.wrappers`): `action_repeat` env steps per
  decision, `shaping` (potential-based, toward or away from occlusion: the optimal policies
  are the env reward's), `starts="finite"` (corner map: starts with finite T*), `horizon`
  (shorter training episodes);
* TensorBoard logs in ``OUT/tb``; a tqdm progress bar;
* evaluation every `eval_every` steps through `vistrack.policies.play` (the same episodes
  the tournament plays, the env's own reward and rules) from fixed seeded starts, logged to
  TensorBoard and ``OUT/eval.jsonl``;
* checkpoints ``OUT/checkpoints/ckpt_<steps>_steps.zip`` (with the SAC replay buffer); a
  resumed run continues from the newest one and its step count (episodes that were in
  flight restart, so a resumed run is not bit-identical to an uninterrupted one);
* the final model ``OUT/NAME.zip`` with its sidecar ``OUT/NAME.json`` (see
  `vistrack.baselines.sb3.adapters`): map, opponents, speeds, steps, seed, evaluation score,
  package version and observation signature.

Steps count learner decisions (SB3's timesteps): ``env_steps = steps * action_repeat``.
Environment arguments are JSON-safe (`TrainConfig.env`): the map is a built-in name or, for
a map file, the map's JSON object, so a model's sidecar rebuilds its env anywhere.
"""

from __future__ import annotations

import importlib.metadata
import json
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from vistrack.baselines.evaluation.scoring import eval_seeds, evaluate
from vistrack.baselines.sb3.adapters import (
    algo_class,
    live_env_kwargs,
    observation_signature,
    use_one_torch_thread,
    write_sidecar,
)
from vistrack.baselines.sb3.train_config import DEFAULT_HYPER, TrainConfig, hyperparameters
from vistrack.envs.errors import InputError, check_out_dir, read_json

RUN_FILE = "run.json"
__all__ = ["DEFAULT_HYPER", "TrainConfig", "hyperparameters", "train"]


def env_kwargs(config: TrainConfig) -> dict[str, Any]:
    """JSON-safe `TrackingEnv` arguments of a run: a map file becomes its JSON object."""
    from vistrack.envs.maps import BUILTIN_MAPS, load_map, map_source, map_to_dict
    from vistrack.envs.maps.playable import check_playable

    kwargs = {**config.game.as_dict(), **config.env}
    params = kwargs.get("map_params", {})
    tmap = load_map(config.map, **(params if config.map in BUILTIN_MAPS and isinstance(params, dict) else {}))
    check_playable(tmap, config.game.radius, map_source(config.map))  # name the file, not its JSON copy
    kwargs["map"] = config.map if config.map in BUILTIN_MAPS else map_to_dict(tmap)
    return kwargs


@dataclass(frozen=True)
class EnvFactory:
    """Builds one monitored single-agent env (picklable, runs inside a SubprocVecEnv worker)."""

    role: str
    against: tuple[str, ...]
    env: dict[str, Any]
    action_repeat: int = 1
    starts: str = "env"
    horizon: int = 0
    shaping: float = 0.0
    gamma: float = 0.99
    action_gain: float = 1.0
    shaping_distance: float = 0.0
    shaping_terminal: str = "zero"

    def __call__(self) -> Any:
        import sys

        import gymnasium as gym
        from stable_baselines3.common.monitor import Monitor

        from vistrack.baselines.sb3.single_agent import EvaderEnv, PursuerEnv
        from vistrack.baselines.sb3.wrappers import ActionGain, ActionRepeat, FiniteStarts, OcclusionShaping

        kwargs = live_env_kwargs(self.env)
        opponents = list(self.against)
        view: Any = EvaderEnv(pursuer=opponents, **kwargs) if self.role == "evader" else \
            PursuerEnv(evader=opponents, **kwargs)
        if self.starts == "finite":
            from vistrack.policies.starts import corner_game

            cfg, corner = view.env.config, corner_game(view.env.map)
            if corner is None:
                raise InputError(f"starts='finite' needs a corner-game map (one convex wedge whose edges run "
                                 f"to the bounds), got {cfg.map!r}")
            view = FiniteStarts(view, corner, cfg.v_p, cfg.v_e)
        if self.horizon > 0:
            view = gym.wrappers.TimeLimit(view, max_episode_steps=self.horizon)
        if self.action_repeat > 1:
            view = ActionRepeat(view, self.action_repeat)
        if self.action_gain != 1.0:
            view = ActionGain(view, self.action_gain)
        if "torch" in sys.modules:  # SB3 (and any learned opponent) loaded torch in this worker
            use_one_torch_thread()
        view = Monitor(view)  # inside the shaping: logged returns are the env's own
        if self.shaping or self.shaping_distance:
            view = OcclusionShaping(view, self.shaping, self.gamma, self.shaping_distance,
                                    terminal=self.shaping_terminal)
        return view


def training_vec_env(config: TrainConfig, *, fallback: bool = True) -> Any:
    """The run's vectorised training envs (not yet seeded: the model seeds them).

    ``vec="batch"``: a `BatchVecEnv` (`vistrack.baselines.make_vec_env`) when every opponent has a
    vectorised batched form, else (with `fallback`) SB3's DummyVecEnv of scalar views.
    """
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    gamma = float(hyperparameters(config)["gamma"])
    if config.vec == "batch":
        from vistrack.baselines.sb3.batch_vec_env import BatchVecEnv

        venv = BatchVecEnv(config.role, config.against, int(config.n_envs or 1), action_repeat=config.action_repeat,
                           action_gain=config.action_gain, horizon=config.horizon, starts=config.starts,
                           shaping=float(config.shaping or 0.0), shaping_distance=float(config.shaping_distance or 0.0),
                           gamma=gamma, shaping_terminal=str(config.shaping_terminal),
                           residual=_residual(config), **live_env_kwargs(env_kwargs(config)))
        if venv.vectorised or not fallback:
            return venv
        venv.close()
    factory = EnvFactory(config.role, config.against, env_kwargs(config), config.action_repeat, config.starts,
                         config.horizon, float(config.shaping or 0.0), gamma, config.action_gain,
                         float(config.shaping_distance or 0.0), str(config.shaping_terminal))
    fns: list[Callable[[], Any]] = [factory] * int(config.n_envs or 1)  # frozen and stateless: one factory builds every env
    if config.vec == "subproc":  # forkserver/spawn, as every pool of vistrack (never fork)
        from vistrack.baselines.tournament.workers import pool_context

        return SubprocVecEnv(fns, start_method=pool_context().get_start_method())
    return DummyVecEnv(fns)


def _residual(config: TrainConfig) -> tuple[str, float] | None:
    """(base, scale) of a residual learner (`vistrack.baselines.sb3.residual`), None otherwise."""
    return None if config.residual is None else (str(config.residual), float(config.residual_scale))


@dataclass(frozen=True)
class TrainResult:
    """What `train` produced: the model and its sidecar, the step count, the learning time in s
    and the checkpoint step it resumed from (None for a fresh run)."""

    model_path: Path
    sidecar: dict[str, Any]
    steps: int
    seconds: float
    resumed_from: int | None = None


def _check_run_dir(out: Path, config: TrainConfig, resume: bool) -> None:
    run_file = out / RUN_FILE
    if not run_file.is_file():
        if resume and out.exists() and any(out.iterdir()):
            raise InputError(f"--resume: {str(out)!r} holds no {RUN_FILE}; not a training run folder")
        return
    if not resume:
        raise InputError(f"output folder {str(out)!r} already holds a training run: pass --resume to "
                         "continue it or choose another --out")
    saved = read_json(run_file, "training run file")
    if not isinstance(saved, dict) or not isinstance(saved.get("config"), dict):
        raise InputError(f"training run file {str(run_file)!r} holds no config object; not a training run folder")
    old = TrainConfig.from_dict(saved["config"])
    diff = [k for k, v in config.to_dict().items() if k != "steps" and old.to_dict()[k] != v]
    if diff:
        raise InputError(f"--resume: the run in {str(out)!r} was started with other settings "
                         f"({', '.join(f'{k}={old.to_dict()[k]!r}' for k in diff)}); resume with the "
                         "same settings (only --steps may change)")


def eval_starts(config: TrainConfig, live: Mapping[str, Any], seeds: Sequence[int]) -> dict[int, Any]:
    """Seeded start positions of the evaluation episodes (finite-T* ones for starts="finite")."""
    if config.starts == "finite":
        from vistrack.baselines.sb3.wrappers import finite_starts

        return finite_starts(dict(live), list(seeds))
    from vistrack.policies.starts import sample_starts

    return sample_starts(live, seeds)


def train(config: TrainConfig, out: str | Path, *, resume: bool = False, progress: bool = True,
          max_seconds: float | None = None, init_from: str | Path | None = None,
          fallback: bool = True) -> TrainResult:
    """Run (or resume) training and save the final model with its sidecar.

    Args:
        config: the run.
        out: the run folder (created; a folder with another run in it is refused).
        resume: continue from the newest checkpoint in `out` (starts fresh if there is none).
        progress: show the progress bar.
        max_seconds: a wall-time budget of the learning loop: learning stops at the first step
            after it, even if `config.steps` is not reached (the model keeps the steps it took);
            the periodic evaluations' time does not count.
        init_from: a saved model (same algorithm and observation layout) whose weights start a
            fresh run (a warm start; steps count from 0); a checkpoint found by `resume` wins.
        fallback: with ``vec="batch"``, fall back to SB3's DummyVecEnv when an opponent has no
            vectorised batched form (False: keep the batch, those opponents in the scalar loop).

    Raises:
        ValueError: bad config, an occupied output folder, or a resume with other settings.
    """
    from vistrack.baselines.sb3.callbacks import (
        Checkpoint,
        KeepBest,
        PlayEval,
        ProgressBar,
        latest_checkpoint,
    )

    out = check_out_dir(out)
    _check_run_dir(out, config, resume)
    kwargs = env_kwargs(config)
    live = live_env_kwargs(kwargs)
    _check_finite_starts(config, live)
    check_hyperparameters(config)
    signature = observation_signature(live, config.agent)
    _check_opponents(config)
    seeds = eval_seeds(config.eval_episodes)
    starts = eval_starts(config, live, seeds) if config.eval_every else {}  # periodic evaluation only
    out.mkdir(parents=True, exist_ok=True)
    ckpt_dir = out / "checkpoints"

    use_one_torch_thread()
    cls = algo_class(config.algo)
    # the warm start plays the batched worlds: no fallback to DummyVecEnv with one
    venv = training_vec_env(config, fallback=fallback and not config.warm_start and config.curriculum_t_star is None
                            and config.residual is None)
    vec_env = type(venv).__name__
    t0 = time.perf_counter()
    try:
        found = latest_checkpoint(ckpt_dir) if resume else None
        model = _model(cls, venv, config, signature, out, found, init_from)
        # written once everything is validated and the model is built: a run refused before
        # leaves no run.json, so the same folder takes a fresh run or a corrected one
        (out / RUN_FILE).write_text(json.dumps({"config": config.to_dict()}, indent=2) + "\n")
        bar = ProgressBar(config.steps, enabled=progress)

        def show(result: dict[str, Any]) -> None:
            bar.set_postfix(eval_win=f"{result['win_rate']:.2f}")

        checkpoint = Checkpoint(ckpt_dir, config.checkpoint_every)
        keep = KeepBest(out, config.role) if config.keep_best else None
        evaluation = PlayEval(lambda m: learner_policy(m, config, "model in training"), config.against, live,
                              seeds, starts, config.eval_every, out / "eval.jsonl", on_result=show, keep_best=keep)
        warm = _warm_start(model, venv, config, out, evaluation) if found is None and config.warm_start else None
        budget = None if max_seconds is None else max(1e-3, max_seconds - (warm.seconds if warm else 0.0))
        remaining = config.steps - model.num_timesteps
        if remaining > 0:
            model.learn(total_timesteps=remaining, callback=[bar, checkpoint, evaluation, *_curriculum(venv, config, model),
                                                                       *_deadline(budget, evaluation)],
                        reset_num_timesteps=found is None, tb_log_name=config.model_name, progress_bar=False)
            checkpoint.save()
            if config.eval_every and evaluation.last_step != model.num_timesteps:
                evaluation.run()  # a learning curve ends at the model the run keeps
        selected = keep.restore(model) if keep is not None else None
    finally:
        venv.close()
    seconds = time.perf_counter() - t0
    final_seeds = eval_seeds(config.final_eval_episodes, base=2_000_000)
    policy = learner_policy(model, config, "trained model")
    score = evaluate(policy, config.against, live, final_seeds, eval_starts(config, live, final_seeds))
    model_path = out / f"{config.model_name}.zip"
    # the log folder is this run's (an absolute path of this machine when --out is one): a saved
    # model is a file to share (and ship), so it leaves the path out; a loader sets its own
    model.save(str(model_path), exclude=["tensorboard_log"])
    meta = sidecar(config, kwargs, signature, int(model.num_timesteps), score, seconds, vec_env)
    meta["warm_start"] = _read_warm(out)
    if config.keep_best:
        meta["selected"] = selected  # the evaluation step whose model was kept (None: none evaluated)
    write_sidecar(model_path, meta)
    return TrainResult(model_path, meta, int(model.num_timesteps), seconds,
                       None if found is None else found[1])


WARM_FILE = "warm_start.json"
WARM_SEED = 7_000_000
"""World seeds of the warm start's collection: seed + WARM_SEED + i (disjoint from evaluation seeds)."""


def _warm_start(model: Any, venv: Any, config: TrainConfig, out: Path, evaluation: Any) -> Any:
    """Behaviour-clone `config.warm_start` into the fresh `model`, then evaluate it (the curve's step 0)."""
    from vistrack.baselines.sb3.warm_start import teacher_names, warm_start
    from vistrack.baselines.sb3.warm_start_oracle import oracle_warm_start

    gamma = float(hyperparameters(config)["gamma"])
    names = teacher_names(str(config.warm_start))  # several: the per-start oracle over them
    args = (config.warm_start_decisions, config.warm_start_epochs, gamma, config.seed + WARM_SEED,
            config.warm_start_dagger)
    result = warm_start(model, venv, names[0], *args) if len(names) == 1 else \
        oracle_warm_start(model, venv, names, *args)
    venv.seed(config.seed)  # learning starts from the run's own seeded worlds, as without a warm start
    (out / WARM_FILE).write_text(json.dumps(result.to_dict(), indent=2) + "\n")
    if config.eval_every:
        evaluation.init_callback(model)
        evaluation.start_clock(offset=result.seconds)
        evaluation.run()
    return result


def _read_warm(out: Path) -> dict[str, Any] | None:
    path = out / WARM_FILE
    return json.loads(path.read_text()) if path.is_file() else None


def _curriculum(venv: Any, config: TrainConfig, model: Any) -> list[Any]:
    """The `TStarCurriculum` callback of `config` (none without one), its cap already set on `venv`
    for the episodes that learning starts with."""
    if config.curriculum_t_star is None:
        return []
    from vistrack.baselines.sb3.callbacks import TStarCurriculum

    curriculum = TStarCurriculum(venv, config.curriculum_t_star, config.curriculum_steps)
    curriculum.apply(model.num_timesteps)
    return [curriculum]


def _deadline(seconds: float | None, evaluation: Any = None) -> list[Any]:
    """The `Deadline` callback of a time budget (none without one); periodic evaluations do not count."""
    from vistrack.baselines.sb3.callbacks import Deadline

    if not seconds:
        return []
    return [Deadline(seconds, (lambda: evaluation.eval_seconds) if evaluation is not None else None)]


def _check_opponents(config: TrainConfig) -> None:
    """Build every opponent once: a bad name fails before any env or worker starts."""
    from vistrack.policies.registry import make

    for name in config.against:
        make(name, "pursuer_0" if config.role == "evader" else "evader_0")
    if config.residual is not None:
        from vistrack.baselines.sb3.residual import check_base

        check_base(config.residual, config.agent)
    if config.warm_start:
        if config.vec != "batch":
            raise InputError("--warm-start needs the batched VecEnv (--vec batch, every opponent with a "
                             f"vectorised form), got --vec {config.vec}")
        from vistrack.baselines.sb3.warm_start import teacher_names

        names = teacher_names(config.warm_start)  # several: the per-start oracle over them
        try:
            for name in names:
                make(name, config.agent)  # the teacher plays the learner's role
        except InputError as exc:
            raise InputError(f"--warm-start: {exc}") from exc
        if len(names) > 1 and config.role != "evader":
            raise InputError(f"--warm-start {config.warm_start!r}: several teachers (the per-start oracle, which "
                             "clones the one that escapes soonest) are for an evader learner; give a pursuer one")


def _model(cls: Any, venv: Any, config: TrainConfig, signature: Mapping[str, Any], out: Path,
           found: tuple[Path, int] | None, init_from: str | Path | None = None) -> Any:
    """A new model, or the checkpoint `found` (path, steps) loaded onto `venv` with fresh seeds
    (without one: the weights of `init_from`, if given, seeded with the run's seed)."""
    from vistrack.baselines.sb3.callbacks import replay_buffer_path

    if found is None and init_from is not None:
        model = cls.load(str(init_from), env=venv, device="cpu", tensorboard_log=str(out / "tb"))
        model.set_random_seed(config.seed)
        return model
    if found is None:
        kwargs = model_kwargs(config, signature)
        try:
            return cls("MlpPolicy", venv, seed=config.seed, device="cpu", verbose=0,
                       tensorboard_log=str(out / "tb"), **kwargs)
        except (TypeError, ValueError, AssertionError) as exc:  # SB3 (or torch) refuses a --hyper value
            raise InputError(f"--hyper: {config.algo.upper()} refuses the hyperparameters {dict(config.hyper)}: "
                             f"{type(exc).__name__}: {exc}") from exc
    model = cls.load(str(found[0]), env=venv, device="cpu", tensorboard_log=str(out / "tb"))
    if config.algo == "sac" and replay_buffer_path(found[0]).is_file():
        model.load_replay_buffer(str(replay_buffer_path(found[0])))
    model.set_random_seed(config.seed + found[1])  # fresh, reproducible streams after a resume
    return model


def check_hyperparameters(config: TrainConfig) -> None:
    """An `InputError` naming `--hyper` for a key that the algorithm's constructor does not take."""
    import inspect

    taken = {name for name in inspect.signature(algo_class(config.algo).__init__).parameters
             if not name.startswith("_")} - {"self", "policy", "env"}
    unknown = sorted(set(config.hyper) - taken)
    if unknown:
        raise InputError(f"--hyper: {config.algo.upper()} takes no argument {', '.join(map(repr, unknown))}; "
                         f"valid: {', '.join(sorted(taken - {'seed', 'device', 'verbose', 'tensorboard_log'}))}")


def _check_finite_starts(config: TrainConfig, live: Mapping[str, Any]) -> None:
    if config.starts != "finite":
        return
    from vistrack.envs.maps import load_map
    from vistrack.policies.starts import corner_game

    env_map = live["map"]
    tmap = env_map if not isinstance(env_map, str) else load_map(env_map, **live.get("map_params", {}))
    if corner_game(tmap) is None:
        raise InputError(f"--starts finite needs a corner-game map (one convex wedge whose edges run to the "
                         f"bounds), got map {config.map!r}")


def learner_policy(model: Any, config: TrainConfig, name: str) -> Any:
    """The model as a `Policy` that acts as it trains (action repeat and gain)."""
    from vistrack.baselines.sb3.adapters import SB3Policy

    return SB3Policy(model, config.agent, name=name, action_repeat=config.action_repeat,
                     action_gain=config.action_gain, residual=_residual(config))


def model_kwargs(config: TrainConfig, signature: Mapping[str, Any]) -> dict[str, Any]:
    """The algorithm's constructor arguments: `hyperparameters` plus the observation scaling."""
    kwargs = hyperparameters(config)
    if config.obs_scale and signature.get("layout"):
        from vistrack.baselines.sb3.features import (
            ScaledObs,
            direction_indices,
            observation_scale,
            sightline_indices,
        )

        extractor: dict[str, list[Any]] = {"scale": observation_scale(signature["layout"])}
        if config.obs_directions:
            extractor["directions"] = direction_indices(signature["layout"])
        line = sightline_indices(signature["layout"]) if config.obs_sightline else None
        if line is not None:
            extractor["sightline"] = line
        kwargs["policy_kwargs"] = {**kwargs.get("policy_kwargs", {}), "features_extractor_class": ScaledObs,
                                   "features_extractor_kwargs": extractor}
    return kwargs


def sidecar(config: TrainConfig, kwargs: Mapping[str, Any], signature: Mapping[str, Any], steps: int,
            score: Mapping[str, Any], seconds: float, vec_env: str = "") -> dict[str, Any]:
    """The metadata saved next to a trained model (`vec_env`: the VecEnv class that ran it)."""
    import stable_baselines3
    import torch

    from vistrack.envs.config import EnvConfig

    env_config = EnvConfig(**live_env_kwargs(kwargs))
    return {
        "name": config.model_name, "algo": config.algo, "role": config.role, "agent": config.agent,
        "map": Path(config.map).stem, "opponents": list(config.against), "env_kwargs": dict(kwargs),
        "speeds": {"v_p": env_config.v_p, "v_e": env_config.v_e}, "dt": env_config.dt,
        "action_repeat": config.action_repeat, "action_gain": config.action_gain, "starts": config.starts, "horizon": config.horizon,
        "shaping": config.shaping, "shaping_distance": config.shaping_distance,
        "obs_scale": config.obs_scale, "obs_directions": config.obs_directions,
        "shaping_terminal": config.shaping_terminal, "obs_sightline": config.obs_sightline,
        "steps": steps, "env_steps": steps * config.action_repeat, "seed": config.seed,
        "residual": None if config.residual is None else {"base": config.residual, "scale": config.residual_scale},
        "train_seconds": round(seconds, 1), "hyper": hyperparameters(config), "n_envs": config.n_envs,
        "vec": vec_env, "eval": dict(score), "observation": dict(signature),
        "versions": {"vistrack": importlib.metadata.version("vistrack"),
                     "stable_baselines3": stable_baselines3.__version__, "torch": torch.__version__},
        "config": config.to_dict(),
    }
