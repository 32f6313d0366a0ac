"""`ShardedVecEnv`: n envs in w worker processes, each stepping its share as a DummyVecEnv.

SB3's ``SubprocVecEnv`` runs one process per env and makes one pipe round trip per env and
step. On a 2-core machine that is shared, the round trips (and the scheduler latency of
waking a process per env) cost more than a lean env step, so a ``DummyVecEnv`` in the
learner's process can beat it. Sharding keeps both cores busy with one round trip per
worker and step: with ``workers=2`` each core steps half of the envs while the learner
waits, then the learner runs the policy on the whole batch.

Semantics are exactly a ``DummyVecEnv`` over all envs in order (auto-reset, terminal
observations, ``TimeLimit.truncated`` infos, seeding env i with seed + i), so a run gives
bit-identical results with either. Import this module only where SB3 is installed.
"""

from __future__ import annotations

import multiprocessing as mp
from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv
from stable_baselines3.common.vec_env.base_vec_env import CloudpickleWrapper, VecEnvIndices


def _worker(remote: Any, parent: Any, fns: CloudpickleWrapper) -> None:
    parent.close()
    venv = DummyVecEnv(fns.var)
    try:
        while True:
            cmd, data = remote.recv()
            if cmd == "step":
                remote.send(venv.step(data))
            elif cmd == "reset":
                venv._seeds, venv._options = list(data[0]), list(data[1])
                obs = venv.reset()
                remote.send((obs, venv.reset_infos))
            elif cmd == "spaces":
                remote.send((venv.observation_space, venv.action_space))
            elif cmd == "call":
                name, args, kwargs = data
                remote.send(getattr(venv, name)(*args, **kwargs))
            elif cmd == "close":
                venv.close()
                remote.send(None)
                break
    except (EOFError, KeyboardInterrupt):
        pass
    finally:
        remote.close()


class ShardedVecEnv(VecEnv):
    """`len(env_fns)` envs split into `workers` contiguous shards, one process each.

    Args:
        env_fns: picklable env constructors (called in the workers).
        workers: number of worker processes (at most one per env).
        start_method: multiprocessing start method (default "forkserver" where available).
    """

    def __init__(self, env_fns: Sequence[Callable[[], gym.Env]], workers: int = 2,
                 start_method: str | None = None) -> None:
        n = len(env_fns)
        if n < 1 or workers < 1:
            raise ValueError(f"need at least one env and one worker, got {n} envs and {workers} workers")
        workers = min(workers, n)
        bounds = np.linspace(0, n, workers + 1).round().astype(int)
        self._slices = [slice(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:], strict=True)]
        method = start_method or ("forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn")
        ctx = mp.get_context(method)
        self._remotes, self._procs = [], []
        for sl in self._slices:
            remote, work = ctx.Pipe()
            proc = ctx.Process(target=_worker, args=(work, remote, CloudpickleWrapper(list(env_fns[sl]))),
                               daemon=True)
            proc.start()
            work.close()
            self._remotes.append(remote)
            self._procs.append(proc)
        self._remotes[0].send(("spaces", None))
        observation_space, action_space = self._remotes[0].recv()
        super().__init__(n, observation_space, action_space)
        self.closed = False

    def step_async(self, actions: np.ndarray) -> None:
        for remote, sl in zip(self._remotes, self._slices, strict=True):
            remote.send(("step", actions[sl]))

    def step_wait(self) -> Any:
        parts = [remote.recv() for remote in self._remotes]
        obs = np.concatenate([p[0] for p in parts])
        rewards = np.concatenate([p[1] for p in parts])
        dones = np.concatenate([p[2] for p in parts])
        infos = [info for p in parts for info in p[3]]
        return obs, rewards, dones, infos

    def reset(self) -> np.ndarray:
        for remote, sl in zip(self._remotes, self._slices, strict=True):
            remote.send(("reset", (self._seeds[sl], self._options[sl])))
        parts = [remote.recv() for remote in self._remotes]
        self.reset_infos = [info for p in parts for info in p[1]]
        self._reset_seeds()
        self._reset_options()
        return np.concatenate([p[0] for p in parts])

    def close(self) -> None:
        if self.closed:
            return
        for remote in self._remotes:
            remote.send(("close", None))
        for remote in self._remotes:
            remote.recv()
            remote.close()
        for proc in self._procs:
            proc.join()
        self.closed = True

    def _call(self, name: str, indices: VecEnvIndices, *args: Any, **kwargs: Any) -> list[Any]:
        """Call DummyVecEnv method `name` with local indices in the workers owning `indices`."""
        wanted = list(self._get_indices(indices))
        calls = []
        for remote, sl in zip(self._remotes, self._slices, strict=True):
            local = [i - sl.start for i in wanted if sl.start <= i < sl.stop]
            if local:
                remote.send(("call", (name, args, {**kwargs, "indices": local})))
                calls.append((remote, local))
        out: list[Any] = []
        for remote, _ in calls:
            got = remote.recv()
            if got is not None:  # set_attr returns nothing
                out.extend(got)
        return out

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return self._call("get_attr", indices, attr_name)

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        self._call("set_attr", indices, attr_name, value)

    def env_method(self, method_name: str, *method_args: Any, indices: VecEnvIndices = None,
                   **method_kwargs: Any) -> list[Any]:
        return self._call("env_method", indices, method_name, *method_args, **method_kwargs)

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        return self._call("env_is_wrapped", indices, wrapper_class)

    def get_images(self) -> Sequence[np.ndarray | None]:
        return [None] * self.num_envs
