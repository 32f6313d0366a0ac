"""How close the pursuit fields' tabulated corner game is to the exact one, and what it costs.

For each map (default `pillars` and `office`), on seeded states: the env's own random starts
(`--starts`) and states along played episodes (`--episodes` of field-time against to-corner,
every 10th step), the field heading (both weightings, the paper's evader term 0.5) is computed
with the tabulated game (the default) and with ``exact=True`` (`solve_grid` at every corner);
printed: the share of states within 5 deg, the 99th percentile and the largest angle between
them, and over every local corner game the share of T within 1% and of verdicts (finite or
pursuer win) that agree. Then the decision time of the field pursuers (CPU, best of
`--repeats` passes over the starts) beside two peers measured in the same run: the same
pursuer with ``exact=True`` and the greedy pursuer.

    python scripts/field_table_accuracy.py --starts 300 --episodes 20
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from tqdm import tqdm

from vistrack.envs.state import WorldState
from vistrack.envs.tracking import TrackingEnv
from vistrack.policies.fields import field_headings, solve_local
from vistrack.policies.map_corners import MapCorners
from vistrack.policies.play import play
from vistrack.policies.registry import make


def sample_states(map_name: str, n_starts: int, n_episodes: int, seed: int) -> list[WorldState]:
    """The env's random starts (seeds seed, seed + 1, ...) and every 10th state of played episodes."""
    env = TrackingEnv(map=map_name)
    out = []
    for k in range(n_starts):
        env.reset(seed=seed + k)
        out.append(env.world_state())
    kw = {"map": map_name, "max_cycles": 400}
    for r in play({"pursuer_0": "field-time", "evader_0": "to-corner"}, range(seed, seed + n_episodes), env_kwargs=kw,
                  record=True):
        tp, te = r.trajectory["pursuer_0"], r.trajectory["evader_0"]
        for i in range(0, len(tp), 10):
            env.reset(seed=seed, options={"pursuer_0": tuple(tp[i]), "evader_0": tuple(te[i])})
            out.append(env.world_state())
    return out


def angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    return math.degrees(math.acos(float(np.clip(np.dot(a, b), -1.0, 1.0))))


def accuracy(states: list[WorldState], map_name: str) -> None:
    errs: dict[str, list[float]] = {"time": [], "distance": []}
    t_ok, verdict_ok, n_local = 0, 0, 0
    for st in tqdm(states, desc=f"{map_name}: table vs exact", unit="state", leave=False):
        p, e = st.positions["pursuer_0"], st.positions["evader_0"]
        v_p, v_e = float(st.max_speeds["pursuer_0"]), float(st.max_speeds["evader_0"])
        mc = MapCorners.of(st.map)
        for w in errs:
            h_tab, _ = field_headings(mc, p[None], e, v_p=v_p, v_e=v_e, weighting=w)
            h_ex, _ = field_headings(mc, p[None], e, v_p=v_p, v_e=v_e, weighting=w, exact=True)
            errs[w].append(angle_deg(h_tab[0], h_ex[0]))
        tab = solve_local(mc, p[None], e, v_p=v_p, v_e=v_e)
        ex = solve_local(mc, p[None], e, v_p=v_p, v_e=v_e, exact=True)
        for k, t in zip(ex.corner, ex.time, strict=True):
            j = np.nonzero(tab.corner == k)[0]
            if not len(j):
                continue
            n_local += 1
            tt = float(tab.time[j[0]])
            verdict_ok += math.isinf(tt) == math.isinf(t)
            t_ok += (math.isinf(tt) and math.isinf(t)) or (math.isfinite(t) and abs(tt - t) <= 0.01 * t)
    print(f"{map_name}: {len(states)} states")
    for w, v in errs.items():
        a = np.array(v)
        print(f"  field-{w:8s} heading vs exact=True: within 5 deg {np.mean(a <= 5) * 100:6.2f}%  "
              f"p99 {np.percentile(a, 99):6.2f} deg  max {a.max():6.2f} deg  (> 5 deg: {int((a > 5).sum())})")
    print(f"  local corner games ({n_local}): T within 1% {t_ok / max(n_local, 1) * 100:.2f}%, "
          f"finite / win verdict agrees {verdict_ok / max(n_local, 1) * 100:.2f}%")


def best_cpu(pol, states: list[WorldState], repeats: int) -> float:
    for st in states:  # warm-up (tables built on first use)
        pol.act(None, st)
    best = math.inf
    for _ in range(repeats):
        t = time.process_time()
        for st in states:
            pol.act(None, st)
        best = min(best, (time.process_time() - t) / len(states))
    return best


def timing(states: list[WorldState], map_name: str, repeats: int) -> None:
    greedy = best_cpu(make("greedy", "pursuer_0"), states, repeats)
    print(f"  decision time (CPU, best of {repeats} over {len(states)} starts); peers: greedy {greedy * 1e3:.3f} ms")
    for w in ("time", "distance"):
        table = best_cpu(make(f"field-{w}", "pursuer_0"), states, repeats)
        exact = best_cpu(make(f"field-{w}", "pursuer_0", exact=True), states[: max(10, len(states) // 5)], 1)
        print(f"    field-{w:8s} table {table * 1e3:.3f} ms   peer exact=True {exact * 1e3:.3f} ms "
              f"({exact / table:.0f}x)   goal <= 1 ms: {'ok' if table <= 1e-3 else 'OVER'}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--maps", nargs="+", default=["pillars", "office"])
    ap.add_argument("--starts", type=int, default=300, help="env random starts per map (default: %(default)s)")
    ap.add_argument("--episodes", type=int, default=20, help="played episodes per map (default: %(default)s)")
    ap.add_argument("--repeats", type=int, default=5, help="timing passes (default: %(default)s)")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    if args.starts < 1 or args.episodes < 0 or args.repeats < 1:
        ap.error("--starts and --repeats must be >= 1, --episodes >= 0")
    for m in args.maps:
        states = sample_states(m, args.starts, args.episodes, args.seed)
        accuracy(states, m)
        timing(states[: args.starts], m, args.repeats)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
