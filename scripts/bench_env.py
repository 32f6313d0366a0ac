"""Env steps per second: vistrack tracking_v0 (corner, pillars maps) beside mpe2's simple_tag.

Actions are sampled before timing (sampling a Box costs ~20 us, more than a lean step); an
episode that ends is reset inside the timed loop, as training would. mpe2 (the ``bench`` extra)
clashes with pygame (mpe2 pulls pygame-ce, same import name), so run this in its own venv:
``make bench`` builds ``.venv-bench``. Without mpe2 the vistrack figures still print.

    python scripts/bench_env.py --steps 20000
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from typing import Any

import numpy as np


class Runner:
    """One env with a pool of pre-sampled actions; `run(steps)` times a stretch of steps."""

    def __init__(self, make: Callable[[], Any], seed: int = 0) -> None:
        self.env = make()
        self.env.reset(seed=seed)
        rng = np.random.default_rng(seed)
        agents = list(self.env.possible_agents)
        spaces = {a: self.env.action_space(a) for a in agents}
        self.pool = [{a: np.clip(rng.uniform(-1.0, 1.0, size=spaces[a].shape), spaces[a].low,
                                 spaces[a].high).astype(np.float32) for a in agents}
                     for _ in range(1024)]
        self.best_wall = 0.0
        self.best_cpu = 0.0

    def run(self, steps: int) -> None:
        env, pool = self.env, self.pool
        env.reset()
        wall, cpu = time.perf_counter(), time.process_time()
        for k in range(steps):
            env.step(pool[k & 1023])
            if not env.agents:
                env.reset()
        wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
        self.best_wall = max(self.best_wall, steps / wall)
        self.best_cpu = max(self.best_cpu, steps / max(cpu, 1e-9))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20_000, help="timed steps per run")
    parser.add_argument("--repeats", type=int, default=3, help="runs per env (best counts)")
    args = parser.parse_args()

    from vistrack.envs.tracking import TrackingEnv

    runners: dict[str, Runner] = {}
    for name in ("corner", "pillars"):
        runners[f"vistrack tracking_v0 map={name}"] = Runner(
            lambda name=name: TrackingEnv(map=name, max_cycles=10**9))
    mpe_label = None
    try:
        import mpe2
    except ImportError:
        print("mpe2 not installed (pip install -e '.[bench]' in a separate venv: see `make bench`)")
    else:
        import importlib

        mod = getattr(mpe2, "simple_tag_v3", None)
        if mod is None:  # mpe2 >= 1.2 ships simple_tag as v4
            mod = importlib.import_module("mpe2.simple_tag_v4")
        mpe_label = f"mpe2 {mod.__name__.rsplit('.', 1)[1]} continuous (1 good, 3 adversaries)"
        runners[mpe_label] = Runner(lambda: mod.parallel_env(continuous_actions=True, max_cycles=10**9))
    for _ in range(args.repeats):  # interleaved rounds: every env sees the same machine load
        for runner in runners.values():
            runner.run(args.steps)
    ref = runners[mpe_label] if mpe_label else None
    width = max(len(k) for k in runners)
    print(f"{'env (best of ' + str(args.repeats) + ' rounds)':<{width}}  steps/s  vs mpe2  "
          "steps/cpu-s  vs mpe2")
    for label, r in runners.items():
        rw = f"{r.best_wall / ref.best_wall:6.1f}x" if ref else "      -"
        rc = f"{r.best_cpu / ref.best_cpu:6.1f}x" if ref else "      -"
        print(f"{label:<{width}}  {r.best_wall:7.0f}  {rw}  {r.best_cpu:11.0f}  {rc}")


if __name__ == "__main__":
    main()
