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


def steps_per_second(make: Callable[[], Any], steps: int, seed: int = 0, repeats: int = 3) -> float:
    """Best of `repeats` timed runs of `steps` parallel-env steps with pre-sampled actions."""
    env = make()
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    agents = list(env.possible_agents)
    pool = [{a: rng.uniform(-1.0, 1.0, size=env.action_space(a).shape).astype(np.float32)
             for a in agents} for _ in range(1024)]
    if getattr(env.action_space(agents[0]), "low", None) is not None:
        low = {a: env.action_space(a).low for a in agents}
        high = {a: env.action_space(a).high for a in agents}
        pool = [{a: np.clip(act[a], low[a], high[a]) for a in agents} for act in pool]
    best = 0.0
    for _ in range(repeats):
        env.reset(seed=seed)
        start = time.perf_counter()
        for k in range(steps):
            env.step(pool[k & 1023])
            if not env.agents:
                env.reset()
        best = max(best, steps / (time.perf_counter() - start))
    env.close()
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20_000, help="timed steps per run")
    parser.add_argument("--repeats", type=int, default=3, help="runs per env (best counts)")
    args = parser.parse_args()

    from vistrack.envs.tracking import TrackingEnv

    rows: list[tuple[str, float]] = []
    for name in ("corner", "pillars"):
        rate = steps_per_second(lambda name=name: TrackingEnv(map=name, max_cycles=10**9), args.steps,
                                repeats=args.repeats)
        rows.append((f"vistrack tracking_v0 map={name}", rate))
    try:
        import mpe2
    except ImportError:
        mpe = None
        print("mpe2 not installed (pip install -e '.[bench]' in a separate venv: see `make bench`)")
    else:
        mod = getattr(mpe2, "simple_tag_v3", None)
        if mod is None:
            import importlib

            mod = importlib.import_module(next(f"mpe2.simple_tag_v{v}" for v in (4, 3)
                                               if importlib.util.find_spec(f"mpe2.simple_tag_v{v}")))
        label = f"mpe2 {mod.__name__.rsplit('.', 1)[1]} continuous (default 1 good, 3 adversaries)"
        mpe = steps_per_second(lambda: mod.parallel_env(continuous_actions=True, max_cycles=10**9),
                               args.steps, repeats=args.repeats)
        rows.append((label, mpe))
    width = max(len(r[0]) for r in rows)
    print(f"{'env':<{width}}  steps/s  vs mpe2")
    for label, rate in rows:
        ratio = f"{rate / mpe:6.1f}x" if mpe else "     -"
        print(f"{label:<{width}}  {rate:7.0f}  {ratio}")


if __name__ == "__main__":
    main()
