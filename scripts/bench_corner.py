"""Benchmark: corner-solver cells per second, vectorised `solve_grid` vs scalar `solve`.

Prints cells/s for the three workloads the figures use (an evader-based partition: many
pursuers against one evader; a pursuer-based one: one pursuer against many evaders; random
pairs), each beside the scalar solver on a sample of the same cells, measured in the same run.

    python scripts/bench_corner.py [--cells 200000] [--scalar 2000] [--repeat 3]
"""

from __future__ import annotations

import argparse
import math
import platform
import time

import numpy as np

from vistrack.policies.corner import solve, solve_grid


def _free_points(rng: np.random.Generator, n: int, theta: float, extent: float = 5.0) -> np.ndarray:
    r = extent * np.sqrt(rng.uniform(0.01, 1.0, n))
    psi = rng.uniform(0.0, 2 * math.pi - theta, n)
    return np.stack([r * np.cos(psi), r * np.sin(psi)], axis=1)


def _best_of(fn, repeat: int) -> float:
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cells", type=int, default=200_000)
    ap.add_argument("--scalar", type=int, default=2_000, help="cells timed with the scalar solver")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    theta, v_e = math.pi / 2, 0.8
    workloads = {
        "evader-based (N pursuers vs 1 evader)": (_free_points(rng, args.cells, theta), np.array([-1.0, 2.0])),
        "pursuer-based (1 pursuer vs N evaders)": (np.array([2.0, 1.0]), _free_points(rng, args.cells, theta)),
        "random pairs": (_free_points(rng, args.cells, theta), _free_points(rng, args.cells, theta)),
    }
    print(f"machine: {platform.processor() or platform.machine()}, numpy {np.__version__}, "
          f"wedge 90 deg, v_e/v_p = {v_e}, {args.cells} cells, best of {args.repeat}")
    print(f"{'workload':42s} {'solve_grid cells/s':>20s} {'solve (scalar) cells/s':>24s} {'speed-up':>9s}")
    for name, (p, e) in workloads.items():
        grid_s = _best_of(lambda p=p, e=e: solve_grid(p, e, wedge_angle=theta, v_e=v_e), args.repeat)
        pn = np.broadcast_to(p, (args.cells, 2)) if p.ndim == 1 else p
        en = np.broadcast_to(e, (args.cells, 2)) if e.ndim == 1 else e
        m = args.scalar

        def scalar(pn=pn, en=en, m=m):
            for i in range(m):
                try:
                    solve(pn[i], en[i], wedge_angle=theta, v_e=v_e)
                except ValueError:  # a cell inside the obstacle (the grid labels it "obstacle")
                    pass

        scalar_s = _best_of(scalar, 1)
        g, s = args.cells / grid_s, m / scalar_s
        print(f"{name:42s} {g:20,.0f} {s:24,.0f} {g / s:8.0f}x")


if __name__ == "__main__":
    main()
