"""Memory over a long batched run: RSS of BatchTrackingEnv stepping 10 million env steps.

Steps `BatchTrackingEnv(B)` with random actions (auto-resets included) and samples the process's
resident set size every `--every` batched steps; prints the samples and the growth from the
first sample after warm-up (the kernels compile and numpy's caches fill in the first steps) to
the end. Exits 1 if the growth exceeds `--max-growth-mb`.

    python scripts/soak_batch.py --env-steps 10000000 --num-envs 1024 --map pillars
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np
from tqdm import tqdm


def rss_mb() -> float:
    """Resident set size of this process in MB (Linux /proc)."""
    with open("/proc/self/statm") as f:
        pages = int(f.read().split()[1])
    import resource

    return pages * resource.getpagesize() / 2**20


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env-steps", type=int, default=10_000_000, help="total env steps (worlds x steps)")
    parser.add_argument("--num-envs", type=int, default=1024)
    parser.add_argument("--map", default="pillars")
    parser.add_argument("--every", type=int, default=500, help="batched steps between RSS samples")
    parser.add_argument("--max-growth-mb", type=float, default=20.0)
    args = parser.parse_args()

    from vistrack.envs import BatchTrackingEnv

    env = BatchTrackingEnv(args.num_envs, map=args.map)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    steps = -(-args.env_steps // args.num_envs)
    samples: list[tuple[int, float]] = []
    ends = 0
    t0 = time.perf_counter()
    for k in tqdm(range(steps), desc=f"{args.map} B={args.num_envs}", unit="step"):
        acts = {a: rng.uniform(-1, 1, (args.num_envs, 2)).astype(np.float32) for a in env.possible_agents}
        _, _, term, trunc, _ = env.step(acts)
        ends += int(term["evader_0"].sum() + trunc["evader_0"].sum())
        if k % args.every == 0 or k == steps - 1:
            samples.append(((k + 1) * args.num_envs, rss_mb()))
    wall = time.perf_counter() - t0
    print(f"{steps * args.num_envs:,} env steps ({steps:,} batched steps of {args.num_envs} worlds, "
          f"{ends:,} episodes ended) in {wall:.0f} s: {steps * args.num_envs / wall:,.0f} env-steps/s")
    print("env steps       RSS MB")
    for n, mb in samples[:: max(1, len(samples) // 12)] + [samples[-1]]:
        print(f"{n:>12,}   {mb:8.1f}")
    base = samples[1][1] if len(samples) > 1 else samples[0][1]
    growth = samples[-1][1] - base
    print(f"growth from {samples[1][0] if len(samples) > 1 else 0:,} env steps to the end: {growth:+.1f} MB "
          f"(limit {args.max_growth_mb} MB); peak {max(mb for _, mb in samples):.1f} MB")
    return 0 if growth <= args.max_growth_mb else 1


if __name__ == "__main__":
    sys.exit(main())
