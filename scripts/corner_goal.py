"""#12's corner-map goal for a learned evader, measured beside its peers on the same starts.

    python scripts/corner_goal.py                                   # ppo-evader-corner, tangent, adversary
    python scripts/corner_goal.py --evaders runs/corner/model.zip tangent adversary --episodes 300

The goal: on the corner map (90 deg, v_e/v_p = 0.8), from the 300 finite-T* stress starts
(`vistrack stress --starts finite`, seeds 0-299), the learned evader escapes at least as often as
`tangent` and the adversary, with a median escape time / T* (over its escapes) <= 1.05 and no
guarantee violation. Every evader plays the analytic corner pursuer from the same seeded starts
(`vistrack.baselines.evaluation.stress.run_stress`); per evader the script prints the escapes
with their 95% Wilson interval, the median and quartiles of escape/T* over the escapes, the share
of starts escaped within 1.05 T*, violations, and the wall time of its run with the load average,
then whether the goal holds for the first evader. ``--json FILE`` writes the rows.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from typing import Any

GOAL_MEDIAN = 1.05


def measure(evader: str, episodes: int, seed: int, progress: bool) -> dict[str, Any]:
    """One evader's stress run against the corner pursuer, folded into the goal's statistics."""
    import numpy as np
    from tqdm import tqdm

    from vistrack.baselines.evaluation.stats import wilson
    from vistrack.baselines.evaluation.stress import StressConfig, run_stress

    cfg = StressConfig(evader=evader, episodes=episodes, seed=seed, starts="finite", wedge_deg=90.0,
                       speed_ratio=0.8)
    t0 = time.perf_counter()
    ratios, violations = [], 0
    for ep in tqdm(run_stress(cfg), total=episodes, desc=f"stress {evader}", disable=not progress,
                   file=sys.stderr, dynamic_ncols=True):
        violations += ep.violation
        if math.isfinite(ep.escape_time):
            ratios.append(ep.ratio)
    r = np.asarray(ratios)
    lo, hi = wilson(len(r), episodes)

    def q(p: float) -> float:
        return float(np.percentile(r, p)) if len(r) else math.inf

    return {"evader": evader, "episodes": episodes, "escapes": len(r), "escapes_ci": [lo, hi],
            "median_ratio": q(50), "ratio_p25": q(25), "ratio_p75": q(75),
            "within_goal": float(np.sum(r <= GOAL_MEDIAN)) / episodes,
            "violations": violations, "seconds": round(time.perf_counter() - t0, 1),
            "load": round(os.getloadavg()[0], 2)}


def verdict(rows: list[dict[str, Any]]) -> str:
    """Whether the first row meets the goal against the others."""
    me, peers = rows[0], rows[1:]
    checks = [f"escapes {me['escapes']} >= {p['evader']}'s {p['escapes']}: {me['escapes'] >= p['escapes']}"
              for p in peers]
    checks.append(f"median escape/T* {me['median_ratio']:.3f} <= {GOAL_MEDIAN}: {me['median_ratio'] <= GOAL_MEDIAN}")
    checks.append(f"violations {me['violations']} == 0: {me['violations'] == 0}")
    ok = all(c.endswith("True") for c in checks)
    return f"goal {'MET' if ok else 'NOT met'} for {me['evader']}: " + "; ".join(checks)


def table(rows: list[dict[str, Any]]) -> str:
    lines = ["| evader | escapes [95%] | escape/T* p25 / median / p75 (escapes) | escaped by 1.05 T* | violations "
             "| wall s (load) |", "|---|---|---|---|---|---|"]
    for r in rows:
        lo, hi = r["escapes_ci"]
        lines.append(f"| `{r['evader']}` | {r['escapes']}/{r['episodes']} [{100 * lo:.0f}, {100 * hi:.0f}]% | "
                     f"{r['ratio_p25']:.3f} / **{r['median_ratio']:.3f}** / {r['ratio_p75']:.3f} | "
                     f"{100 * r['within_goal']:.1f}% | {r['violations']} | {r['seconds']:.0f} ({r['load']}) |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--evaders", nargs="+", default=["ppo-evader-corner", "tangent", "adversary"],
                        help="the evader under test first, then its peers (names or model paths)")
    parser.add_argument("--episodes", type=int, default=300)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", default=None, help="also write the rows to this file")
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_args(argv)
    from vistrack.baselines.sb3.adapters import use_one_torch_thread
    from vistrack.envs.errors import InputError
    from vistrack.policies.registry import make

    use_one_torch_thread()
    try:
        for name in args.evaders:
            make(name, "evader_0")
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    rows = [measure(name, args.episodes, args.seed, not args.no_progress) for name in args.evaders]
    print(table(rows))
    print(verdict(rows))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
