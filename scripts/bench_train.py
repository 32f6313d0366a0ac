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

The machine is shared, so each row interleaves `--rounds` measurements of the VecEnv and of the
peer and prints the best wall-clock rate of each, and the median rate per CPU second of this
process (the work each takes, which other jobs' load does not inflate).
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


def learn_rate(make_venv: Any, config: TrainConfig, steps: int) -> tuple[float, float]:
    """(learner steps per wall s, per CPU s of this process) of PPO with `config`'s model (model.learn only)."""
    venv = make_venv()
    signature = observation_signature(env_kwargs(config), config.agent)
    model = algo_class(config.algo)("MlpPolicy", venv, seed=config.seed, device="cpu", verbose=0,
                                    **model_kwargs(config, signature))
    venv.reset()
    for _ in range(4):  # warm-up: compiled kernels loaded, opponents' first decisions
        venv.step(np.zeros((venv.num_envs, 2), dtype=np.float32))
    t0, c0 = time.perf_counter(), time.process_time()
    model.learn(total_timesteps=steps)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    venv.close()
    return model.num_timesteps / wall, model.num_timesteps / cpu


def measure(against: str, vec: str, n: int, args: argparse.Namespace) -> dict[str, Any]:
    """The run's VecEnv and the trivial peer, `args.rounds` interleaved rounds each."""
    config = TrainConfig(role="evader", against=(against,), map=args.map, steps=args.steps, n_envs=n, vec=vec,
                         eval_every=0, checkpoint_every=0, action_repeat=args.action_repeat)
    kind = type(probe := training_vec_env(config, fallback=False)).__name__  # the batch even for scalar-loop opponents
    episode = max(1, GameParams().max_cycles // args.action_repeat)
    rollout = n * int(model_kwargs(config, {}).get("n_steps", 128))
    steps = max(args.steps, 2 * rollout)  # whole rollouts and updates in every measurement
    real, peer = [], []
    for _ in range(args.rounds):
        peer.append(learn_rate(lambda: trivial_vec_env(n, probe, episode), config, steps))
        real.append(learn_rate(lambda: training_vec_env(config, fallback=False), config, steps))
    probe.close()
    best = max(r[0] for r in real), max(p[0] for p in peer)
    cpu = float(np.median([r[1] for r in real])), float(np.median([p[1] for p in peer]))
    return {"kind": kind, "wall": best, "cpu": cpu, "steps": steps}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=16_384, help="learner steps per measurement (at least 2 rollouts)")
    parser.add_argument("--rounds", type=int, default=3, help="interleaved rounds (VecEnv, peer) per row")
    parser.add_argument("--map", default="pillars")
    parser.add_argument("--against", nargs="+", default=["greedy", "corner", "field-time"])
    parser.add_argument("--vecs", nargs="+", default=["batch"], choices=["batch", "dummy", "subproc"])
    parser.add_argument("--num-envs", type=int, nargs="+", default=[64])
    parser.add_argument("--action-repeat", type=int, default=4)
    args = parser.parse_args()
    use_one_torch_thread()
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"cores: {os.cpu_count()}, load average {load:.1f}, map {args.map}, evader learner, PPO "
          f"(vistrack train defaults), action repeat {args.action_repeat}, torch 1 thread, best of "
          f"{args.rounds} interleaved rounds (wall) / median (CPU)\n")
    print("| opponent | VecEnv | envs | learner steps/s (wall) | SB3 ceiling (wall) | ratio (wall) "
          "| learner steps per CPU s | ceiling per CPU s | ratio (CPU) |")
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|")
    for against, vec, n in itertools.product(args.against, args.vecs, args.num_envs):
        m = measure(against, vec, n, args)
        (w, wp), (c, cp) = m["wall"], m["cpu"]
        print(f"| {against} | {m['kind']} | {n} | {w:,.0f} | {wp:,.0f} | {100 * w / wp:.0f}% "
              f"| {c:,.0f} | {cp:,.0f} | {100 * c / cp:.0f}% |", flush=True)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"\nload average at the end: {load:.1f}")


if __name__ == "__main__":
    main()
