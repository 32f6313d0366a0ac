"""Benchmark: PPO learner steps/s of `vistrack train`'s learning loop, beside SB3's own ceiling.

    .venv/bin/python scripts/bench_train.py                         # greedy, corner, field-time on pillars
    .venv/bin/python scripts/bench_train.py --against greedy --num-envs 64 256 --steps 40000
    .venv/bin/python scripts/bench_train.py --vecs batch dummy       # the scalar DummyVecEnv path too

For every (opponent, VecEnv kind, number of envs) it builds the training VecEnv exactly as
`vistrack train` does (`vec="batch"`: `vistrack.baselines.make_vec_env`, the batched engine and
batched opponents; `vec="dummy"`: SB3's DummyVecEnv of scalar single-agent views), the same PPO
model (`vistrack train`'s default hyperparameters and observation scaling), and times
``model.learn`` (env steps, opponents and gradient updates; no evaluation, no checkpoints).

The peer, measured in the same run with the same model, hyperparameters and number of envs: a
trivial batched SB3 VecEnv of the same observation and action spaces whose step costs next to
nothing (random observations, episodes of `max_cycles / action_repeat` decisions): SB3's own
learner ceiling on this machine. The ratio of the two is the figure of merit (issue #12's goals:
>= 30% against greedy, >= 15% against corner and field-time). torch runs on one thread.
"""

from __future__ import annotations

import argparse
import itertools
import os
import time
from typing import Any

import numpy as np

from vistrack.baselines.sb3.adapters import algo_class, observation_signature, use_one_torch_thread
from vistrack.baselines.sb3.train import TrainConfig, env_kwargs, model_kwargs, training_vec_env
from vistrack.envs.params import GameParams


def trivial_vec_env(num_envs: int, like: Any, episode: int) -> Any:
    """An SB3 VecEnv with `like`'s spaces whose step costs next to nothing (the learner's ceiling)."""
    from stable_baselines3.common.vec_env.base_vec_env import VecEnv

    class TrivialVecEnv(VecEnv):
        def __init__(self) -> None:
            self.render_mode = None
            super().__init__(num_envs, like.observation_space, like.action_space)
            self._rng = np.random.default_rng(0)
            self._t = np.zeros(num_envs, dtype=np.int64)
            shape = (num_envs, *like.observation_space.shape)
            self._obs = self._rng.uniform(-1, 1, size=(64, *shape)).astype(np.float32)
            self._k = 0

        def reset(self) -> np.ndarray:
            self._t[:] = 0
            return self._obs[0].copy()

        def step_async(self, actions: np.ndarray) -> None:
            self._a = actions

        def step_wait(self) -> Any:
            self._t += 1
            self._k = (self._k + 1) % 64
            done = self._t >= episode
            obs = self._obs[self._k].copy()
            infos: list[dict[str, Any]] = [{} for _ in range(num_envs)]
            for i in np.flatnonzero(done):
                infos[i] = {"terminal_observation": obs[i], "TimeLimit.truncated": True}
            self._t[done] = 0
            return obs, -np.abs(self._a[:, 0]).astype(np.float32), done, infos

        def close(self) -> None: ...
        def get_attr(self, name: str, indices: Any = None) -> list[Any]:
            return [getattr(self, name)] * num_envs
        def set_attr(self, name: str, value: Any, indices: Any = None) -> None: ...
        def env_method(self, *args: Any, **kwargs: Any) -> list[Any]:
            return []
        def env_is_wrapped(self, wrapper_class: Any, indices: Any = None) -> list[bool]:
            return [False] * num_envs

    return TrivialVecEnv()


def learn_rate(venv: Any, config: TrainConfig, steps: int) -> float:
    """Learner steps/s of PPO with `config`'s model on `venv` (model.learn only)."""
    signature = observation_signature(env_kwargs(config), config.agent)
    model = algo_class(config.algo)("MlpPolicy", venv, seed=config.seed, device="cpu", verbose=0,
                                    **model_kwargs(config, signature))
    model.learn(total_timesteps=min(steps // 10, 4096))   # warm-up: numba caches, first rollout
    t0 = time.perf_counter()
    model.learn(total_timesteps=steps, reset_num_timesteps=False)
    rate = (model.num_timesteps - min(steps // 10, 4096)) / (time.perf_counter() - t0)
    venv.close()
    return rate


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=30_000, help="learner steps per measurement")
    parser.add_argument("--map", default="pillars")
    parser.add_argument("--against", nargs="+", default=["greedy", "corner", "field-time"])
    parser.add_argument("--vecs", nargs="+", default=["batch"], choices=["batch", "dummy", "subproc"])
    parser.add_argument("--num-envs", type=int, nargs="+", default=[64, 256])
    parser.add_argument("--action-repeat", type=int, default=4)
    args = parser.parse_args()
    use_one_torch_thread()
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"cores: {os.cpu_count()}, load average {load:.1f}, map {args.map}, evader learner, PPO, "
          f"{args.steps} learner steps per row, action repeat {args.action_repeat}, torch 1 thread\n")
    print("| opponent | VecEnv | envs | learner steps/s | env steps/s | SB3 ceiling (trivial VecEnv) | ratio |")
    print("|---|---|---:|---:|---:|---:|---:|")
    ceilings: dict[int, float] = {}
    for against, vec, n in itertools.product(args.against, args.vecs, args.num_envs):
        config = TrainConfig(role="evader", against=(against,), map=args.map, steps=args.steps, n_envs=n, vec=vec,
                             eval_every=0, checkpoint_every=0, action_repeat=args.action_repeat)
        venv = training_vec_env(config, fallback=False)  # the batch even for scalar-loop opponents
        kind = type(venv).__name__
        if n not in ceilings:  # the peer: the same model on a trivial VecEnv of the same spaces
            episode = max(1, GameParams().max_cycles // args.action_repeat)
            ceilings[n] = learn_rate(trivial_vec_env(n, venv, episode), config, args.steps)
        rate = learn_rate(venv, config, args.steps)
        print(f"| {against} | {kind} | {n} | {rate:,.0f} | {rate * args.action_repeat:,.0f} | {ceilings[n]:,.0f} "
              f"| {100 * rate / ceilings[n]:.0f}% |", flush=True)


if __name__ == "__main__":
    main()
