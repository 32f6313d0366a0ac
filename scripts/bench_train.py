"""Benchmark: training steps per second of `vistrack train` on this machine (not a timed test).

    .venv/bin/python scripts/bench_train.py                  # PPO and SAC, subproc vs dummy VecEnvs
    .venv/bin/python scripts/bench_train.py --steps 20000 --maps pillars --algos ppo

For every (map, algo, vec) it times `train()` with evaluation and checkpoints off (only the
learning loop: env steps plus gradient updates), against one pursuer (greedy by default), and prints one
Markdown table row, together with the raw steps/s of one single-agent view stepped with
pre-sampled random actions (the env and the opponent alone, no learner). The peer, measured
in the same run: the same SB3 algorithm with the same number of envs on Gymnasium's
``Pendulum-v1`` (a trivial env: SB3's own overhead on this machine) in a DummyVecEnv.
"""

from __future__ import annotations

import argparse
import itertools
import os
import tempfile
import time

import numpy as np

from vistrack.baselines.sb3.train import TrainConfig, train


def view_steps_per_second(map_name: str, against: str, steps: int) -> float:
    """Raw steps/s of EvaderEnv(pursuer=against) with pre-sampled actions, resets included."""
    from vistrack.baselines.sb3.single_agent import EvaderEnv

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
    parser.add_argument("--vecs", nargs="+", default=["dummy", "subproc"])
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
    print("\npeer: SB3 on Gymnasium Pendulum-v1, DummyVecEnv, same steps and hyperparameters\n")
    print("| algo | envs | learner steps/s |")
    print("|---|---:|---:|")
    for algo, n_envs in itertools.product(args.algos, args.n_envs):
        print(f"| {algo} | {n_envs} | {pendulum_steps_per_second(algo, n_envs, args.steps):.0f} |", flush=True)


def pendulum_steps_per_second(algo: str, n_envs: int, steps: int) -> float:
    """SB3's learning-loop speed on a trivial env with `vistrack train`'s default hyperparameters."""
    from stable_baselines3.common.env_util import make_vec_env

    from vistrack.baselines.sb3.adapters import algo_class, use_one_torch_thread
    from vistrack.baselines.sb3.train import DEFAULT_HYPER

    use_one_torch_thread()
    venv = make_vec_env("Pendulum-v1", n_envs=n_envs, seed=0)
    model = algo_class(algo)("MlpPolicy", venv, seed=0, **DEFAULT_HYPER[algo])
    t0 = time.perf_counter()
    model.learn(total_timesteps=steps)
    rate = steps / (time.perf_counter() - t0)
    venv.close()
    return rate


if __name__ == "__main__":
    main()
