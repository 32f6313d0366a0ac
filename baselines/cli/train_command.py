"""`vistrack train`: train an evader or a pursuer with PPO or SAC (see vistrack.baselines.sb3.train)."""

from __future__ import annotations

import argparse
import json
from collections.abc import Sequence
from typing import Any

HELP = "train a learned evader or pursuer (stable-baselines3 PPO/SAC) against fixed opponents"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--role", required=True, choices=("evader", "pursuer"), help="the learner's role")
    parser.add_argument("--against", required=True, nargs="+", metavar="POLICY",
                        help="opponent policy names or model paths; several (or comma-separated) form a "
                             "pool sampled per episode")
    parser.add_argument("--map", default="corner", help="built-in map name or JSON map file (default corner)")
    parser.add_argument("--algo", default="ppo", choices=("ppo", "sac"))
    parser.add_argument("--steps", type=int, default=100_000, help="learner steps (decisions; env steps = steps x --action-repeat)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", required=True, help="run folder (model, sidecar, checkpoints, TensorBoard)")
    parser.add_argument("--resume", action="store_true",
                        help="continue the run in --out from its newest checkpoint (same settings)")
    parser.add_argument("--name", default=None, help="model name (default <algo>-<role>-<map>)")
    parser.add_argument("--env", action="append", default=[], metavar="KEY=VALUE",
                        help="env argument, value parsed as JSON (e.g. v_e=0.8, map_params={\"wedge_angle\":1.2})")
    parser.add_argument("--hyper", action="append", default=[], metavar="KEY=VALUE",
                        help="algorithm argument, value parsed as JSON (e.g. learning_rate=1e-3)")
    parser.add_argument("--action-repeat", type=int, default=4,
                        help="env steps per learner decision; --steps counts decisions (default 4)")
    parser.add_argument("--action-gain", type=float, default=1.0,
                        help="multiply the learner's actions by this (pair with log_std_init=-ln(gain))")
    parser.add_argument("--starts", default="env", choices=("env", "finite"),
                        help="env: the env's random starts; finite: corner-map starts with finite T* (default env)")
    parser.add_argument("--horizon", type=int, default=0,
                        help="truncate training episodes after this many env steps (0: full episodes)")
    parser.add_argument("--shaping", type=float, default=None,
                        help="potential-based occlusion shaping weight per m (default +1 for evaders, "
                             "-1 for pursuers; 0: the env's reward only)")
    parser.add_argument("--shaping-distance", type=float, default=None,
                        help="shaping weight per m of pursuer-evader distance (default 0 for evaders, "
                             "1 for pursuers: closing in is rewarded)")
    parser.add_argument("--shaping-terminal", default=None, choices=("zero", "keep"),
                        help="shaping potential after LOS breaks: zero (policy-invariant) or keep (charges a "
                             "pursuer the distance it lost LOS at); default zero for evaders, keep for pursuers")
    parser.add_argument("--obs-directions", default=None, action=argparse.BooleanOptionalAction,
                        help="feed the MLP the unit vector toward the opponent (default: on for pursuers)")
    parser.add_argument("--n-envs", type=int, default=8, help="vectorised envs (default 8)")
    parser.add_argument("--vec", default="auto", choices=("auto", "sharded", "subproc", "dummy"),
                        help="sharded: the envs split over 2 worker processes; subproc: one process per env "
                             "(SB3 SubprocVecEnv); dummy: all in the learner's process; auto (default): "
                             "sharded when 2 cores are idle, else dummy. Results are identical.")
    parser.add_argument("--eval-every", type=int, default=20_000, help="steps between evaluations (0: off)")
    parser.add_argument("--eval-episodes", type=int, default=20, help="episodes per opponent per evaluation")
    parser.add_argument("--final-eval-episodes", type=int, default=100,
                        help="episodes per opponent of the final evaluation (the sidecar's score)")
    parser.add_argument("--checkpoint-every", type=int, default=20_000, help="steps between checkpoints")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--json", action="store_true", help="print the sidecar as JSON")


def run(args: argparse.Namespace) -> int:
    from vistrack.baselines.sb3.train import TrainConfig, train

    against = tuple(name for item in args.against for name in item.split(",") if name)
    config = TrainConfig(role=args.role, against=against, map=args.map, algo=args.algo, steps=args.steps,
                         seed=args.seed, env=parse_assignments(args.env, "--env"),
                         hyper=parse_assignments(args.hyper, "--hyper"), n_envs=args.n_envs, vec=args.vec,
                         eval_every=args.eval_every, eval_episodes=args.eval_episodes,
                         final_eval_episodes=args.final_eval_episodes,
                         checkpoint_every=args.checkpoint_every, name=args.name,
                         action_repeat=args.action_repeat, starts=args.starts, horizon=args.horizon, shaping=args.shaping, action_gain=args.action_gain,
                         shaping_distance=args.shaping_distance, shaping_terminal=args.shaping_terminal,
                         obs_directions=args.obs_directions)
    result = train(config, args.out, resume=args.resume, progress=not args.no_progress)
    if args.json:
        print(json.dumps(result.sidecar, indent=2))
    else:
        ev = result.sidecar["eval"]
        print(f"saved {result.model_path} ({result.steps} steps in {result.seconds:.0f} s, "
              f"{result.steps / max(result.seconds, 1e-9):.0f} steps/s)")
        for name, s in ev["opponents"].items():
            lo, hi = s["win_rate_ci"]
            print(f"  vs {name}: {config.role} wins {100 * s['win_rate']:.1f}% [{100 * lo:.1f}, {100 * hi:.1f}] "
                  f"of {s['episodes']}, mean tracking time {s['tracking_time']:.2f} s")
    return 0


def parse_assignments(items: Sequence[str], what: str) -> dict[str, Any]:
    """``["key=value", ...]`` -> dict, values parsed as JSON when they parse (else strings)."""
    out: dict[str, Any] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ValueError(f"{what} must look like key=value, got {item!r}")
        try:
            out[key] = json.loads(value)
        except json.JSONDecodeError:
            out[key] = value
    return out
