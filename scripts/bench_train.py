"""Benchmark: training steps per second of `vistrack train` on this machine (not a timed test).

    .venv/bin/python scripts/bench_train.py                  # PPO and SAC, subproc vs dummy VecEnvs
    .venv/bin/python scripts/bench_train.py --steps 20000 --maps pillars --algos ppo

For every (map, algo, vec) it times `train()` with evaluation and checkpoints off (only the
learning loop: env steps plus gradient updates), against one pursuer (greedy by default), and prints one
Markdown table row, together with the raw steps/s of one single-agent view stepped with
pre-sampled random actions (the env and the opponent alone, no learner).
"""

from __future__ import annotations

import argparse
import itertools
import os
import tempfile
import time

import numpy as np

from vistrack.baselines.train import TrainConfig, train


def view_steps_per_second(map_name: str, against: str, steps: int) -> float:
    """Raw steps/s of EvaderEnv(pursuer=against) with pre-sampled actions, resets included."""
    from vistrack.baselines.single_agent import EvaderEnv

    env = EvaderEnv(pursuer=against, map=map_name)
    actions = np.random.default_rng(0).uniform(-1, 1, size=(steps, 2)).astype(np.float32)
    env.reset(seed=0)
    t0 = time.perf_counter()
    for a in actions:
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
    return steps / (time.perf_counter() - t0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=10_000, help="training steps per measurement")
    parser.add_argument("--maps", nargs="+", default=["corner", "pillars"])
    parser.add_argument("--algos", nargs="+", default=["ppo", "sac"])
    parser.add_argument("--vecs", nargs="+", default=["subproc", "dummy"])
    parser.add_argument("--n-envs", type=int, nargs="+", default=[2, 8])
    parser.add_argument("--action-repeat", type=int, default=4)
    parser.add_argument("--against", default="greedy", help="the fixed pursuer the evader trains against")
    args = parser.parse_args()
    print(f"cores: {os.cpu_count()}, {args.steps} learner steps per row, action repeat {args.action_repeat}, "
          f"evader vs {args.against}\n")
    print("| map | algo | VecEnv | envs | learner steps/s | env steps/s | env alone steps/s |")
    print("|---|---|---|---:|---:|---:|---:|")
    for map_name in args.maps:
        raw = view_steps_per_second(map_name, args.against, 3_000)
        for algo, vec, n_envs in itertools.product(args.algos, args.vecs, args.n_envs):
            config = TrainConfig(role="evader", against=(args.against,), map=map_name, algo=algo,
                                 steps=args.steps, n_envs=n_envs, vec=vec, eval_every=0,
                                 checkpoint_every=0, final_eval_episodes=1,
                                 action_repeat=args.action_repeat)
            with tempfile.TemporaryDirectory() as out:
                t0 = time.perf_counter()
                result = train(config, out, progress=False)
                wall = time.perf_counter() - t0
            # result.seconds: the learning loop only (VecEnv start-up and the final eval excluded)
            rate = result.steps / result.seconds
            print(f"| {map_name} | {algo} | {vec} | {n_envs} | {rate:.0f} | {rate * args.action_repeat:.0f} "
                  f"| {raw:.0f} |  <!-- wall {wall:.1f} s -->", flush=True)


if __name__ == "__main__":
    main()
