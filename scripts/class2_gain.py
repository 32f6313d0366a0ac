"""How much the exit search (the default class-2 rule) gains over the paper's literal class-2 rule.

The sample (seeded, reproducible): each draw picks a wedge angle uniform in [30, 150] deg and a
speed ratio a = v_e / v_p uniform in [0.3, 1.5], then 400 random start pairs (radii uniform in
[0.5, 5], polar angles uniform over free space, pursuers in U and L); the first pair that
`solve` puts in class 2 is kept. For every kept start both rules are solved with the scalar
`solve`:

* paper: `class2="paper"`: the largest feasible switching time T1, then ride l_t until the
  angular speeds part (or until the ride wins: l_t reaches S*, or the pursuer reaches O);
* exit (default): every stage-1 root, the best straight exit from each ride, the best total.

Printed: how often each rule ends in a loss (finite T*), and over the starts where the paper's
rule loses: in how many the exit rule tracks longer, the gain (T_exit / T_paper - 1) as min /
median / 90th percentile / max, and how many of them become pursuer wins.

    python scripts/class2_gain.py --starts 200 --seed 0
"""

from __future__ import annotations

import argparse

import numpy as np
from tqdm import tqdm

from vistrack.policies.corner import solve
from vistrack.policies.corner.sampling import random_game


def class2_starts(n: int, seed: int) -> list[tuple[np.ndarray, np.ndarray, float, float]]:
    """n class-2 starts of the sample described in the module docstring."""
    rng = np.random.default_rng(seed)
    out = []
    with tqdm(total=n, desc="drawing class-2 starts", unit="start") as bar:
        while len(out) < n:
            theta, a, ps, es = random_game(rng, 400)
            for p, e in zip(ps, es, strict=True):
                if solve(p, e, wedge_angle=theta, v_e=a).strategy == "class2":
                    out.append((p, e, theta, a))
                    bar.update(1)
                    break
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--starts", type=int, default=200, help="class-2 starts in the sample (default: %(default)s)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the sample (default: %(default)s)")
    args = ap.parse_args(argv)
    if args.starts < 1:
        ap.error("--starts must be >= 1")
    rows = []
    for p, e, theta, a in tqdm(class2_starts(args.starts, args.seed), desc="solving both rules", unit="start"):
        paper = solve(p, e, wedge_angle=theta, v_e=a, class2="paper").time
        exit_ = solve(p, e, wedge_angle=theta, v_e=a).time
        rows.append((paper, exit_))
    paper, exit_ = np.array(rows).T
    lost = np.isfinite(paper)
    print(f"sample: {args.starts} class-2 starts (seed {args.seed}; wedges 30-150 deg, v_e/v_p in [0.3, 1.5])")
    print(f"  paper's rule ends in a loss (finite T*): {int(lost.sum())}; exit rule: {int(np.isfinite(exit_).sum())}")
    print(f"  exit rule below the paper's anywhere: {int((exit_ < paper * (1 - 1e-9)).sum())} (must be 0)")
    if lost.any():
        longer = exit_[lost] > paper[lost] * (1 + 1e-6)
        wins = np.isinf(exit_[lost])
        fin = lost & np.isfinite(exit_)
        gain = exit_[fin] / paper[fin] - 1.0
        print(f"  of the {int(lost.sum())} lost by the paper's rule: the exit rule tracks longer in {int(longer.sum())}, "
              f"{int(wins.sum())} become pursuer wins")
        if len(gain):
            q = np.percentile(gain, [0, 50, 90, 100]) * 100
            print(f"  gain where both are finite ({len(gain)}): min {q[0]:+.3f}%, median {q[1]:+.2f}%, "
                  f"p90 {q[2]:+.2f}%, max {q[3]:+.2f}% of the paper's T*")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
