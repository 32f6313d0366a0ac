"""Where a `BatchTrackingEnv.step` goes: time per world-step of each phase, random actions.

Runs B worlds of a map with random actions (a pool drawn before timing; finished worlds
auto-reset inside the timed loop, as in `scripts/bench_batch.py`) and wraps the env's parts in
timers: the action checks (`commands`), motion (`MotionKernel.move`), sight (`_los`), the
observation kernel (`BatchObserver.observe`), the auto-reset (`_autoreset`: placement of the new
starts and their observations), infos and rewards; "rest of step" is the step's Python and numpy
glue around them. Then the observation kernel's own parts, each timed alone on the same
positions: the range scan, the nearest corners and the remaining entries. Times are best of
`--rounds` rounds, in microseconds of CPU time (this thread's, which other jobs' load inflates
far less than wall time) per world-step (one thread; the machine's load average is printed with
them).

    python scripts/profile_batch.py --map pillars --b 1024
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict
from collections.abc import Callable
from typing import Any

import numpy as np
from benchtools import load


class Timers:
    """Accumulated CPU seconds per named phase, exclusive: a phase called inside another (the
    auto-reset's own sight and observations) counts in its own row only."""

    def __init__(self) -> None:
        self.t: dict[str, float] = defaultdict(float)
        self._stack: list[float] = []  # time spent in nested phases, per open phase

    def wrap(self, name: str, f: Callable[..., Any]) -> Callable[..., Any]:
        def timed(*args: Any, **kwargs: Any) -> Any:
            self._stack.append(0.0)
            t0 = time.thread_time()
            try:
                return f(*args, **kwargs)
            finally:
                spent = time.thread_time() - t0
                nested = self._stack.pop()
                self.t[name] += spent - nested
                if self._stack:
                    self._stack[-1] += spent
        return timed


def instrument(env: Any, timers: Timers) -> None:
    """Wraps the env's phases (instance attributes shadow the methods)."""
    import vistrack.envs.batch.env as env_mod

    env_mod.commands = timers.wrap("actions (commands)", env_mod.commands)
    env._motion.move = timers.wrap("motion (move kernel)", env._motion.move)
    if hasattr(env._sight, "fill_los"):
        env._sight.fill_los = timers.wrap("sight (LOS matrices)", env._sight.fill_los)
    else:  # the engine before fill_los (1a0c59b and earlier)
        env._los = timers.wrap("sight (LOS matrices)", env._los)
    env._observer.observe = timers.wrap("observation (kernel + alloc)", env._observer.observe)
    env._autoreset = timers.wrap("auto-reset (placement, final obs/infos)", env._autoreset)
    env._infos = timers.wrap("infos", env._infos)
    env._rewards = timers.wrap("rewards (callable rewards only, since outcome.py)", env._rewards)


def phases(map_name: str, b: int, steps: int, rounds: int) -> tuple[dict[str, float], float]:
    """(microseconds per world-step of each phase, of the whole step), best round each."""
    import vistrack.envs.batch.env as env_mod
    from vistrack.envs import BatchTrackingEnv

    saved = env_mod.commands
    best: dict[str, float] = {}
    total = np.inf
    try:
        for _ in range(rounds):
            env_mod.commands = saved
            env = BatchTrackingEnv(b, map=map_name)
            env.reset(seed=0)
            rng = np.random.default_rng(0)
            pool = [{a: rng.uniform(-1, 1, (b, 2)).astype(np.float32) for a in env.possible_agents}
                    for _ in range(8)]
            for k in range(20):
                env.step(pool[k & 7])
            timers = Timers()
            instrument(env, timers)
            t0 = time.thread_time()
            for k in range(steps):
                env.step(pool[k & 7])
            elapsed = time.thread_time() - t0
            total = min(total, elapsed / (steps * b) * 1e6)
            for name, t in timers.t.items():
                best[name] = min(best.get(name, np.inf), t / (steps * b) * 1e6)
    finally:
        env_mod.commands = saved
    return best, total


def kernel_parts(map_name: str, b: int, seconds: float) -> dict[str, float]:
    """Microseconds per world (all its agents) of the observation kernel's parts, each timed
    alone on the same positions (compiled loops over the agents)."""
    import numba

    from vistrack.envs import BatchTrackingEnv
    try:
        from vistrack.envs.batch.observe import _nearest, scan_soa_one
    except ImportError:  # an engine before them: only the whole kernel
        return {}

    @numba.njit(_nrt=False)
    def scan_all(pn, soa, rays):  # pragma: no cover - compiled
        for i in range(len(pn)):
            scan_soa_one(pn[i, 0], pn[i, 1], soa, 1.0, rays)

    @numba.njit(_nrt=False)
    def corners_all(pn, pts, need, top_d, order):  # pragma: no cover - compiled
        for i in range(len(pn)):
            _nearest(pn[i, 0], pn[i, 1], pts, need, top_d, order)

    env = BatchTrackingEnv(b, map=map_name)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(20):
        env.step({a: rng.uniform(-1, 1, (b, 2)) for a in env.possible_agents})
    obs = env._observer
    o = obs.o
    pn = np.ascontiguousarray(env.pos.reshape(-1, 2) * o._inv)
    soa = obs._consts[8]
    rays = np.empty(max(soa.shape[2], 1))
    need = max(min(len(o._corner_cols), len(o._corners_n)), 1)
    top_d, order = np.empty(need), np.empty(need, dtype=np.int64)

    def rate(f: Callable[[], Any]) -> float:
        f()
        n, t0 = 0, time.thread_time()
        while time.thread_time() - t0 < seconds:
            f()
            n += 1
        return (time.thread_time() - t0) / n / b * 1e6

    args = (env.pos, env.vel, env.los, env.steps / env._cycles)
    out = {"observe kernel (all of it)": rate(lambda: obs.observe(*args))}
    if not obs.ray_index:
        out["  range scan (brute force, rays as vectors)"] = rate(lambda: scan_all(pn, soa, rays))
    if not obs.corner_index and len(o._corners_n):
        out["  nearest corners (brute force)"] = rate(lambda: corners_all(pn, o._corners_n, need, top_d, order))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--map", default="pillars")
    parser.add_argument("--b", type=int, default=1024)
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--seconds", type=float, default=1.0)
    parser.add_argument("--cprofile", action="store_true", help="also print cProfile's top functions")
    args = parser.parse_args()
    import numba

    numba.set_num_threads(1)
    print(f"{args.map}, B = {args.b}, random actions ({load()})")
    best, total = phases(args.map, args.b, args.steps, args.rounds)
    print(f"{'phase':<50} {'CPU us / world-step':>20} {'share':>7}")
    for name, t in sorted(best.items(), key=lambda kv: -kv[1]):
        print(f"{name:<50} {t:>20.3f} {t / total:>6.0%}")
    inner = sum(best.values())
    print(f"{'rest of step (Python and numpy glue)':<50} {total - inner:>20.3f} {(total - inner) / total:>6.0%}")
    print(f"{'whole step':<50} {total:>20.3f}  ({1e6 / total:,.0f} env-steps per CPU s)")
    print("\nobservation kernel parts, each alone on the same positions:")
    for name, t in kernel_parts(args.map, args.b, args.seconds).items():
        print(f"  {name:<50} {t:>10.3f} us / world")
    if args.cprofile:
        import cProfile
        import pstats

        from vistrack.envs import BatchTrackingEnv

        env = BatchTrackingEnv(args.b, map=args.map)
        env.reset(seed=0)
        rng = np.random.default_rng(0)
        pool = [{a: rng.uniform(-1, 1, (args.b, 2)) for a in env.possible_agents} for _ in range(8)]
        env.step(pool[0])
        prof = cProfile.Profile()
        prof.enable()
        for k in range(args.steps):
            env.step(pool[k & 7])
        prof.disable()
        pstats.Stats(prof).sort_stats("tottime").print_stats(25)
    print(f"({load()} at the end)")


if __name__ == "__main__":
    main()
