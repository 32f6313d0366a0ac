"""#12's corner-map goal for a learned evader, measured beside its peers on the same starts.

    python scripts/corner_goal.py                                   # ppo-evader-corner, tangent, adversary
    python scripts/corner_goal.py --evaders runs/corner/model.zip tangent adversary --episodes 300
    python scripts/corner_goal.py --radius 0.01 --evaders ppo-evader-corner tangent adversary adversary@4

The goal: on the corner map (90 deg, v_e/v_p = 0.8), from the 300 finite-T* stress starts
(`vistrack stress --starts finite`, seeds 0-299), the learned evader escapes at least as often as
`tangent` and the adversary, with a median escape time / T* (over its escapes) <= 1.05 and no
guarantee violation. Every evader plays the analytic corner pursuer from the same seeded starts
(`vistrack.baselines.evaluation.stress.run_stress`); per evader the script prints the escapes
with their 95% Wilson interval, the median and quartiles of escape/T* over the escapes, the share
of starts escaped within 1.05 T*, violations, and the wall time of its run with the load average,
then whether the goal holds for the first evader. ``--json FILE`` writes the rows.

``--radius R`` plays the agents as discs of radius R m instead of the game's 0.1 m. T* is the value
of the point game of §III (its point evader reaches the vertex O, the disc evader cannot), so
``--radius 0.01`` measures the goal in the theory's own setting. The stress starts are drawn the
same way (seeds 0-299, finite T*, the plan realisable for discs of that radius), but the env draws
positions in the free space shrunk by the radius, so each start moves slightly (about 1%: seed 1's
evader is 4.25 m from O instead of 4.21) and T* with it; compare radii by their statistics, not
start by start. ``NAME@K`` is NAME holding each action
for K env steps (`corner_diagnose.Held`: a learned evader's action repeat, on an analytic one).

`better_on_goal` is the rule `scripts/train_shipped.py --keep-better` ships a retrained corner
evader by: no worse on any of the goal's measures (escapes, median escape/T*, violations) and
better on at least one.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path
from typing import Any

GOAL_MEDIAN = 1.05


def measure(evader: str, episodes: int = 300, seed: int = 0, progress: bool = True,
            radius: float | None = None) -> dict[str, Any]:
    """One evader's stress run against the corner pursuer, folded into the goal's statistics
    (`radius`: the agents' radius in m; None: the game's default, 0.1)."""
    import numpy as np
    from tqdm import tqdm

    from vistrack.baselines.evaluation.stats import wilson
    from vistrack.baselines.evaluation.stress import StressConfig, run_stress
    from vistrack.envs.params import GameParams

    game = GameParams() if radius is None else GameParams(radius=radius)
    cfg = StressConfig(game=game, evader=evader, episodes=episodes, seed=seed, starts="finite", wedge_deg=90.0,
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
            "violations": violations, "radius": game.radius, "seconds": round(time.perf_counter() - t0, 1),
            "load": round(os.getloadavg()[0], 2)}


def better_on_goal(new: dict[str, Any], old: dict[str, Any]) -> bool:
    """Whether `new` beats `old` on the goal's measures (rows of `measure` on the same starts): no
    fewer escapes, no larger median escape/T*, no more violations, and better on at least one."""
    keys = [(new["escapes"], old["escapes"]), (-new["median_ratio"], -old["median_ratio"]),
            (-new["violations"], -old["violations"])]
    return all(a >= b for a, b in keys) and any(a > b for a, b in keys)


def verdict(rows: list[dict[str, Any]]) -> str:
    """Whether the first row meets the goal against the others."""
    me, peers = rows[0], rows[1:]
    if not peers:
        return (f"goal not judged for {me['evader']}: its escapes need peers (e.g. --evaders {me['evader']} tangent "
                f"adversary); median escape/T* {me['median_ratio']:.3f}, violations {me['violations']}")
    checks = [f"escapes {me['escapes']} >= {p['evader']}'s {p['escapes']}: {me['escapes'] >= p['escapes']}"
              for p in peers]
    checks.append(f"median escape/T* {me['median_ratio']:.3f} <= {GOAL_MEDIAN}: {me['median_ratio'] <= GOAL_MEDIAN}")
    checks.append(f"violations {me['violations']} == 0: {me['violations'] == 0}")
    ok = all(c.endswith("True") for c in checks)
    return f"goal {'MET' if ok else 'NOT met'} for {me['evader']}: " + "; ".join(checks)


def table(rows: list[dict[str, Any]]) -> str:
    lines = ["| evader | radius | escapes [95%] | escape/T* p25 / median / p75 (escapes) | escaped by 1.05 T* "
             "| violations | wall s (load) |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        lo, hi = r["escapes_ci"]
        lines.append(f"| `{r['evader']}` | {r.get('radius', 0.1):g} m | {r['escapes']}/{r['episodes']} [{100 * lo:.0f}, {100 * hi:.0f}]% | "
                     f"{r['ratio_p25']:.3f} / **{r['median_ratio']:.3f}** / {r['ratio_p75']:.3f} | "
                     f"{100 * r['within_goal']:.1f}% | {r['violations']} | {r['seconds']:.0f} ({r['load']}) |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--evaders", nargs="+", default=["ppo-evader-corner", "tangent", "adversary"],
                        help="the evader under test first, then its peers (names or model paths)")
    parser.add_argument("--episodes", type=int, default=300)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--radius", type=float, default=None,
                        help="the agents' radius in m (default: the game's, 0.1; 0.01: point-like, T*'s own setting)")
    parser.add_argument("--json", default=None, help="also write the rows to this file")
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_args(argv)
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from corner_diagnose import register_held
    from pydantic import ValidationError

    from vistrack.baselines.sb3.adapters import use_one_torch_thread
    from vistrack.envs.errors import InputError
    from vistrack.envs.params import GameParams, one_line
    from vistrack.policies.registry import make

    use_one_torch_thread()
    try:
        if args.radius is not None:
            GameParams(radius=args.radius)
        for name in args.evaders:
            register_held(name)
            make(name, "evader_0")
    except ValidationError as exc:
        print(f"error: {one_line(exc, '--radius: ', quote=False)}", file=sys.stderr)
        return 2
    except (InputError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    rows = [measure(name, args.episodes, args.seed, not args.no_progress, args.radius) for name in args.evaders]
    print(table(rows))
    print(verdict(rows))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
