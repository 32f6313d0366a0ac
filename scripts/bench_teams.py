"""Cost of a batched team decision beside a single pursuer's batched decision, measured in one run.

A *team decision* is every pursuer's action of a coordinated team (`make_batch("team-field-time")`
for each of `pursuer_0..n-1`, the teammates sharing one assignment per snapshot, as they do in
every batch loop) in all B worlds of a `BatchTrackingEnv(B, n_pursuers=n, n_evaders=m)`. Its peer
is one batched `field-time` pursuer's decision in all B worlds of the 1 x 1 env on the same map,
and, for reference, the n independent `field-time` pursuers of the same team worlds. States:
starts of seeded batches, advanced `--warm` steps with the team playing `to-corner` evaders
(so the assignment meets mid-episode states, not only starts). Rounds interleave the forms so
every one sees the same machine load; the best round counts; the ratio is team / single, and per
pursuer team / (n x single) (a team of n pursuers makes n decisions: each needs its own field).

    python scripts/bench_teams.py --b 1024 --rounds 3 --settings pillars:2x1 office:2x1 pillars:3x2
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np


def states(map_name: str, n: int, m: int, b: int, warm: int, seed: int) -> tuple[dict, object]:
    """(obs, BatchWorldState) of a batch after `warm` steps of the team against to-corner."""
    from vistrack.envs import BatchTrackingEnv
    from vistrack.policies import make_batch

    env = BatchTrackingEnv(b, map=map_name, n_pursuers=n, n_evaders=m)
    obs, _ = env.reset(seed=seed)
    pols = {a: make_batch("team-field-time" if a.startswith("pursuer") else "to-corner", a) for a in env.agents}
    for p in pols.values():
        p.reset(seed=seed)
    for _ in range(warm):
        st = env.world_state()
        obs = env.step({a: p.act(obs[a], st) for a, p in pols.items()})[0]
    return obs, env.world_state()


def timed(fn) -> float:
    t = time.process_time()
    fn()
    return time.process_time() - t


def team_decision(name: str, n: int, obs: dict, state) -> float:
    from vistrack.policies import make_batch
    from vistrack.policies.batch import team_assign

    pols = [make_batch(name, f"pursuer_{i}") for i in range(n)]
    for p in pols:
        p.reset(seed=0)
    for p in pols:   # untimed: every world starts its episode here (per-world seed bookkeeping, once per episode)
        p.act(obs[p.agent], state)
    team_assign._last.clear()  # no assignment carried over from that act or another form's decision
    return timed(lambda: [p.act(obs[p.agent], state) for p in pols])


def main() -> None:
    from vistrack.baselines.layouts import setting_arg

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--b", type=int, default=1024, help="worlds B")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--warm", type=int, default=20, help="steps played before the timed decisions")
    ap.add_argument("--settings", nargs="+", type=setting_arg, default=["pillars:2x1", "office:2x1", "pillars:3x2"],
                    help="MAP:NxM team settings")
    args = ap.parse_args()

    print(f"B = {args.b}, rounds = {args.rounds} (best counts), CPU seconds per decision of all B worlds; "
          f"load average {os.getloadavg()[0]:.1f}")
    print("| setting | team-field-time (all n pursuers) | team-corner | n x field-time (independent) "
          "| 1 x field-time (1x1 env, same map) | team-field-time / single | team-corner / single "
          "| team-field-time / (n x single) |")
    print("|---|---|---|---|---|---|---|---|")
    for setting in args.settings:
        map_name, nm = setting.split(":")
        n, m = (int(x) for x in nm.split("x"))
        best = {"team": np.inf, "corner": np.inf, "indep": np.inf, "single": np.inf}
        for r in range(args.rounds):
            obs, st = states(map_name, n, m, args.b, args.warm, seed=100 * r)
            obs1, st1 = states(map_name, 1, 1, args.b, args.warm, seed=100 * r)
            best["team"] = min(best["team"], team_decision("team-field-time", n, obs, st))
            best["single"] = min(best["single"], team_decision("field-time", 1, obs1, st1))
            best["corner"] = min(best["corner"], team_decision("team-corner", n, obs, st))
            best["indep"] = min(best["indep"], team_decision("field-time", n, obs, st))
        s = best["single"]
        print(f"| {map_name} {n}x{m} | {best['team']:.3f} s | {best['corner']:.3f} s | {best['indep']:.3f} s "
              f"| {s:.3f} s | {best['team'] / s:.2f}x | {best['corner'] / s:.2f}x | {best['team'] / (n * s):.2f}x |",
              flush=True)
    print(f"load average at the end {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
