"""Decision time of every registered policy on the 19-vertex `pillars` map (goal: <= 1 ms).

States are the env's own seeded random starts (mutually visible, in free space), drawn before timing.
Each policy decides on every state once untimed (warm-up: the pursuit fields' game tables
are built on first use), then `--repeats` passes are timed with CPU time (this machine is
shared); the best pass counts. Printed beside two peers measured in the same run: the greedy
pursuer (the cheapest useful policy) and the raw exact line-of-sight query between the two
players (`vistrack.envs.visibility.line_of_sight`), which every env step performs. Three
reference rows follow (not the goal's setting): the fields with exact local games
(``exact=True``) and the corner pursuer on the corner map, where every decision is an exact
scalar solve (its guarantee needs the exact trajectory). Learned policies (with the ``rl``
extra) decide from the env's observation of each state; they are reset before every call so that each call is a model inference, not a held action.

    python scripts/bench_policies.py --states 200 --repeats 5
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from vistrack.envs.state import WorldState
from vistrack.envs.visibility import line_of_sight
from vistrack.policies.map_corners import MapCorners
from vistrack.policies.registry import entries, make


def states(map_name: str, n: int, seed: int) -> list[tuple[WorldState, dict[str, np.ndarray]]]:
    """The env's own random valid starts (seeds seed, seed + 1, ...): (world state, observations)."""
    from vistrack.envs.tracking import TrackingEnv

    env = TrackingEnv(map=map_name)
    out = []
    for k in range(n):
        obs, _ = env.reset(seed=seed + k)
        out.append((env.world_state(), obs))
    env.close()
    return out


def best_cpu_per_call(fn, items: list, repeats: int) -> float:
    """Best-of-`repeats` CPU seconds per call of fn over items."""
    best = float("inf")
    for _ in range(repeats):
        t = time.process_time()
        for it in items:
            fn(it)
        best = min(best, (time.process_time() - t) / len(items))
    return best


def _decide(pol):
    return lambda s: pol.act(None, s)


def _infer(pol):
    return lambda item: (pol.reset(), pol.act(*item))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--map", default="pillars")
    ap.add_argument("--states", type=int, default=200)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    pairs = states(args.map, args.states, args.seed)
    sts = [st for st, _ in pairs]
    n_vertices = sum(len(p) for p in sts[0].map.obstacles)
    print(f"map {args.map!r}: {n_vertices} vertices, {len(MapCorners.of(sts[0].map).vertices)} convex; "
          f"{len(sts)} states, best of {args.repeats} passes, CPU time per decision")
    occ = sts[0].map
    los = best_cpu_per_call(lambda s: line_of_sight(s.positions["pursuer_0"], s.positions["evader_0"], occ),
                            sts, args.repeats)
    rows = [("peer: line_of_sight query", "-", los)]
    from vistrack.baselines.layouts import shipped_layouts

    layouts = shipped_layouts()
    for entry in entries():
        agent = f"{entry.role}_0"
        if layouts.get(entry.name, (1, 1)) != (1, 1):  # a team-trained model observes a team layout
            print(f"skipped {entry.name}: trained for the {'x'.join(map(str, layouts[entry.name]))} team game")
            continue
        pol = make(entry.name, agent)
        pol.reset(seed=0)
        if entry.kind == "learned":
            items, decide = [(obs[agent], st) for st, obs in pairs], _infer(pol)
        else:
            items, decide = sts, _decide(pol)
        for it in items:  # warm-up, untimed
            decide(it)
        rows.append((f"{entry.role} {entry.name}", entry.kind, best_cpu_per_call(decide, items, args.repeats)))
    # for reference, not the goal's setting: the exact local games, and the corner pursuer on
    # the corner map, where it calls the exact scalar solver every step (its guarantee needs it)
    for weighting in ("distance", "time"):
        pol = make(f"field-{weighting}", "pursuer_0", exact=True)
        few = sts[: max(10, len(sts) // 10)]
        rows.append((f"pursuer field-{weighting} exact=True", "analytic", best_cpu_per_call(_decide(pol), few, 1)))
    corner_states = [st for st, _ in states("corner", max(10, len(sts) // 10), args.seed)]
    pol = make("corner", "pursuer_0")
    rows.append(("pursuer corner, corner map", "analytic",
                 best_cpu_per_call(lambda s: (pol.reset(), pol.act(None, s)), corner_states, 1)))
    greedy = next(t for name, _, t in rows if name == "pursuer greedy")
    print(f"{'policy':32s} {'kind':9s} {'ms/decision':>12s} {'x greedy':>9s}  goal <= 1 ms")
    for name, kind, t in rows:
        ok = "ok" if t <= 1e-3 else "OVER"
        print(f"{name:32s} {kind:9s} {t * 1e3:12.3f} {t / greedy:9.1f}  {ok}")


if __name__ == "__main__":
    main()
