"""Env-steps/s of BatchTrackingEnv beside the scalar env and VMAS simple_tag, measured in one run.

For each map (corner, pillars) and batch size B (1, 64, 1024, 4096): `BatchTrackingEnv(B)` with
random actions (a pool sampled before timing; finished worlds auto-reset inside the timed loop,
as training would see them), the scalar `TrackingEnv` (one world, reset when it ends), and VMAS
`simple_tag` (torch on the CPU, `torch.set_num_threads(1)`, the same B, continuous actions, its
default 1 good agent + 3 adversaries + 2 landmarks; VMAS never ends an episode here). Rounds are
interleaved so every peer sees the same machine load; the best round counts. Then the kernels at
B = 1024 on pillars: numba against the numpy forms the scalar env uses.

VMAS comes with the `bench` extra (`make bench` builds `.venv-bench`, CPU torch first); without
it the vistrack figures still print. A column for batched opponent policies hooks in through
`OPPONENTS` (name -> factory of a function (obs, state) -> actions), empty until batched policies
exist; `--opponent NAME` selects one.

    python scripts/bench_batch.py --sizes 1 64 1024 4096 --seconds 1.5
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from collections.abc import Callable
from typing import Any

import numpy as np

ActFn = Callable[[dict[str, np.ndarray], Any], dict[str, np.ndarray]]
OPPONENTS: dict[str, Callable[[Any, str], ActFn]] = {}
"""Batched opponents for the "with batched opponents" column: name -> (env, agent) -> act(obs,
state) giving that agent's (B, 2) actions (e.g. `vistrack.policies.make_batch` once it exists)."""


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next(ln.split(":", 1)[1].strip() for ln in f if ln.startswith("model name"))
    except (OSError, StopIteration):
        pass
    import numba

    return (f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, numpy {np.__version__}, "
            f"numba {numba.__version__}")


def timed(step: Callable[[int], None], seconds: float) -> float:
    """Calls per second of step(k), run for about `seconds` after a warm-up call."""
    step(0)
    n, t0 = 0, time.perf_counter()
    while True:
        step(n)
        n += 1
        elapsed = time.perf_counter() - t0
        if elapsed >= seconds:
            return n / elapsed


class BatchRunner:
    def __init__(self, b: int, map_name: str, opponent: str | None = None) -> None:
        from vistrack.envs import BatchTrackingEnv

        self.b = b
        self.env = BatchTrackingEnv(b, map=map_name)
        self.obs, _ = self.env.reset(seed=0)
        rng = np.random.default_rng(0)
        self.pool = [{a: rng.uniform(-1, 1, (b, 2)).astype(np.float32) for a in self.env.possible_agents}
                     for _ in range(8)]
        self.actor = OPPONENTS[opponent](self.env, "pursuer_0") if opponent else None

    def step(self, k: int) -> None:
        acts = self.pool[k & 7]
        if self.actor is not None:
            acts = {**acts, "pursuer_0": self.actor(self.obs, self.env.world_state())}
        self.obs = self.env.step(acts)[0]


class ScalarRunner:
    def __init__(self, map_name: str) -> None:
        from vistrack.envs.tracking import TrackingEnv

        self.b = 1
        self.env = TrackingEnv(map=map_name)
        self.env.reset(seed=0)
        rng = np.random.default_rng(0)
        self.pool = [{a: rng.uniform(-1, 1, 2).astype(np.float32) for a in self.env.possible_agents}
                     for _ in range(1024)]

    def step(self, k: int) -> None:
        self.env.step(self.pool[k & 1023])
        if not self.env.agents:
            self.env.reset()


class VmasRunner:
    def __init__(self, b: int) -> None:
        import torch
        import vmas

        torch.set_num_threads(1)
        self.b = b
        self.env = vmas.make_env("simple_tag", num_envs=b, device="cpu", continuous_actions=True, seed=0)
        self.env.reset()
        g = torch.Generator().manual_seed(0)
        self.pool = [[torch.rand((b, 2), generator=g) * 2 - 1 for _ in self.env.agents] for _ in range(8)]

    def step(self, k: int) -> None:
        self.env.step(self.pool[k & 7])


def kernels(seconds: float) -> list[tuple[str, float, str, float]]:
    """(kernel, numba calls/s, numpy form, its calls/s) at B = 1024 on pillars."""
    from vistrack.envs import BatchTrackingEnv
    from vistrack.envs.visibility import line_of_sight_many

    env = BatchTrackingEnv(1024, map="pillars")
    env.reset(seed=0)
    s = env.world_state()
    p, e = s.positions[:, 0].copy(), s.positions[:, 1].copy()
    pn = s.positions.reshape(-1, 2) * env._scalar._observer._inv
    rays = np.empty((len(pn), env.config.n_rays))
    obs_mod = __import__("vistrack.envs.batch.observe", fromlist=["scan"])
    caster = env._scalar._observer._rays
    out = [("sight, 1024 segments", timed(lambda k: env._sight.sees(p, e), seconds),
            "visibility.line_of_sight_many", timed(lambda k: line_of_sight_many(p, e, env.map), seconds)),
           ("range scan, 2048 x 16 rays", timed(lambda k: obs_mod.scan(pn, env._observer._table, 1.0, rays), seconds),
            "visibility.RayCaster", timed(lambda k: caster(pn), seconds))]
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 64, 1024, 4096])
    parser.add_argument("--maps", nargs="+", default=["corner", "pillars"])
    parser.add_argument("--seconds", type=float, default=1.5, help="timed seconds per run")
    parser.add_argument("--rounds", type=int, default=2, help="interleaved rounds (best counts)")
    parser.add_argument("--opponent", choices=sorted(OPPONENTS) or None, default=None,
                        help="batched opponent for an extra column (none registered yet)")
    parser.add_argument("--no-kernels", action="store_true", help="skip the kernel comparison")
    args = parser.parse_args()

    try:
        import vmas  # noqa: F401
        has_vmas = True
    except ImportError:
        has_vmas = False
        print("vmas not installed (the bench extra; `make bench` builds .venv-bench): no VMAS column")
    runners: dict[tuple[str, str, int], Any] = {}
    for m in args.maps:
        runners[("scalar", m, 1)] = ScalarRunner(m)
        for b in args.sizes:
            runners[("batch", m, b)] = BatchRunner(b, m)
            if args.opponent:
                runners[("opponent", m, b)] = BatchRunner(b, m, args.opponent)
    if has_vmas:
        for b in args.sizes:
            runners[("vmas", "simple_tag", b)] = VmasRunner(b)
    best: dict[tuple[str, str, int], float] = {}
    for _ in range(args.rounds):
        for key, r in runners.items():
            rate = timed(r.step, args.seconds) * r.b
            best[key] = max(best.get(key, 0.0), rate)
    print(f"machine: {machine()}")
    print(f"env-steps/s (best of {args.rounds} interleaved rounds of {args.seconds} s; random actions)")
    head = f"{'map':<8} {'B':>5}  {'batch':>10}  {'vs scalar':>9}  {'VMAS simple_tag':>15}  {'vs VMAS':>7}"
    if args.opponent:
        head += f"  {'with ' + args.opponent:>14}"
    print(head)
    for m in args.maps:
        scalar = best[("scalar", m, 1)]
        for b in args.sizes:
            rate = best[("batch", m, b)]
            vm = best.get(("vmas", "simple_tag", b))
            row = (f"{m:<8} {b:>5}  {rate:>10,.0f}  {rate / scalar:>8.1f}x  "
                   f"{(f'{vm:,.0f}' if vm else '-'):>15}  {(f'{rate / vm:.1f}x' if vm else '-'):>7}")
            if args.opponent:
                row += f"  {best[('opponent', m, b)]:>14,.0f}"
            print(row)
        print(f"{m:<8} {'scalar':>5}  {scalar:>10,.0f}  (TrackingEnv, one world)")
    if not args.no_kernels:
        print("\nkernels at B = 1024 on pillars (calls/s): numba vs the numpy form of the scalar env")
        for name, nb, np_name, npy in kernels(args.seconds):
            print(f"  {name:<28} numba {nb:>9,.0f}   {np_name:<30} {npy:>9,.0f}   ({nb / npy:.1f}x)")


if __name__ == "__main__":
    main()
