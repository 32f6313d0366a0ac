"""Env-steps/s of BatchTrackingEnv beside the scalar env and VMAS simple_tag, measured in one run.

For each map (corner, pillars) and batch size B (1, 64, 1024, 4096): `BatchTrackingEnv(B)` with
random actions (a pool sampled before timing; finished worlds auto-reset inside the timed loop,
as training would see them), the scalar `TrackingEnv` (one world, reset when it ends), and VMAS
`simple_tag` (torch on the CPU, `torch.set_num_threads(1)`, the same B, continuous actions, its
default 1 good agent + 3 adversaries + 2 landmarks; VMAS never ends an episode here). Rounds are
interleaved so every peer sees the same machine load; the best round counts. Then the kernels at
B = 1024 on pillars: numba against the numpy forms the scalar env uses.

VMAS comes with the `bench` extra (`make bench` builds `.venv-bench`, CPU torch first); without
it the vistrack figures still print.

Batched policies (`vistrack.policies.make_batch`):

* `--opponent NAME ...` adds a column per pursuer NAME: env-steps/s with that batched pursuer
  choosing the pursuer's actions every step (its decision is inside the timed loop; the evader
  plays random actions), beside the random-action figure of the same run;
* `--policies NAME ...` (default: every built-in policy) prints decisions/s of each batched policy
  at `--decision-b` worlds on `pillars` (and `corner` for the corner pursuer and the tangent
  evader), on states of a running batch, beside the scalar policy's decisions/s on the same
  states (one `act` per world on ``state.world(i)``) measured in the same run, per wall second
  and per CPU second of the process (the machine's load average is printed with them).

    python scripts/bench_batch.py --sizes 1 64 1024 4096 --seconds 1.5 --opponent greedy field-time
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from typing import Any

import numpy as np
from benchtools import load, machine, timed, timed_cpu

ActFn = Callable[[dict[str, np.ndarray], Any], np.ndarray]
BUILTIN = {"pursuer": ["random", "greedy", "keep-distance", "corner", "field-distance", "field-time",
                       "max-min-escape"],
           "evader": ["random", "waypoints", "to-corner", "tangent"]}


def batched_policy(name: str, agent: str) -> ActFn:
    """A batched policy for `agent`: act(obs, state) -> (B, 2) (worlds that auto-reset restart it
    through the policy's own episode check, `vistrack.policies.batch`)."""
    from vistrack.policies import make_batch

    pol = make_batch(name, agent)
    pol.reset(seed=0)
    return lambda obs, state: pol.act(obs[agent], state)


class BatchRunner:
    def __init__(self, b: int, map_name: str, opponent: str | None = None) -> None:
        from vistrack.envs import BatchTrackingEnv

        self.b = b
        self.env = BatchTrackingEnv(b, map=map_name)
        self.obs, _ = self.env.reset(seed=0)
        rng = np.random.default_rng(0)
        self.pool = [{a: rng.uniform(-1, 1, (b, 2)).astype(np.float32) for a in self.env.possible_agents}
                     for _ in range(8)]
        self.actor = batched_policy(opponent, "pursuer_0") if opponent else None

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


Rates = tuple[float, float, float, float]  # batched per wall s, per CPU s; scalar per wall s, per CPU s


def decisions(names: dict[str, list[str]], b: int, seconds: float) -> list[tuple[str, str, str, Rates, bool]]:
    """(policy, agent, map, decisions/s (`Rates`), vectorised) at B = b worlds.

    Both cycle through 8 consecutive states of a batch run with random actions (distinct states,
    so that no memo of the last solves answers a repeated question)."""
    from vistrack.envs import BatchTrackingEnv

    out = []
    runs: dict[str, list[tuple[dict[str, np.ndarray], Any]]] = {}
    for role, group in names.items():
        agent = f"{role}_0"
        for name in group:
            for m in (["pillars", "corner"] if name in ("corner", "tangent", "adversary") else ["pillars"]):
                if m not in runs:
                    env = BatchTrackingEnv(b, map=m)
                    obs, _ = env.reset(seed=0)
                    rng = np.random.default_rng(0)
                    runs[m] = []
                    for t in range(28):
                        obs = env.step({a: rng.uniform(-1, 1, (b, 2)) for a in env.possible_agents})[0]
                        if t >= 20:
                            runs[m].append((obs, env.world_state()))
                rates, vec = measure(name, agent, runs[m], b, seconds)
                out.append((name, agent, m, rates, vec))
    return out


def measure(name: str, agent: str, states: list[tuple[dict[str, np.ndarray], Any]], b: int,
            seconds: float) -> tuple[Rates, bool]:
    """(decisions/s, vectorised) of policy `name` cycling through `states`, batched and scalar."""
    from vistrack.policies import make, make_batch

    pol = make_batch(name, agent)
    pol.reset(seed=0)
    bw, bc = timed_cpu(lambda k: pol.act(states[k % 8][0][agent], states[k % 8][1]), seconds)
    n = min(b, 64)
    scalar = [make(name, agent) for _ in range(n)]
    worlds = [[s.world(i) for i in range(n)] for _, s in states]
    for i, p in enumerate(scalar):
        p.reset(i)

    def one(k: int) -> None:
        i, j = k % n, (k // n) % 8
        scalar[i].act(states[j][0][agent][i], worlds[j][i])

    sw, sc = timed_cpu(one, seconds)
    return (bw * b, bc * b, sw, sc), pol.vectorised


def kernels(seconds: float) -> list[tuple[str, float, str, float]]:
    """(kernel, numba calls/s, numpy form, its calls/s) at B = 1024 on pillars."""
    from vistrack.envs import BatchTrackingEnv
    from vistrack.envs.visibility import line_of_sight_many

    env = BatchTrackingEnv(1024, map="pillars")
    env.reset(seed=0)
    s = env.world_state()
    p, e = s.positions[:, 0].copy(), s.positions[:, 1].copy()
    pn = np.ascontiguousarray(s.positions.reshape(-1, 2) * env._scalar._observer._inv)
    rays = np.empty((len(pn), env.config.n_rays))
    obs_mod = __import__("vistrack.envs.batch.observe", fromlist=["scan"])
    caster = env._scalar._observer._rays
    out = [("sight, 1024 segments", timed(lambda k: env._sight.sees(p, e), seconds),
            "visibility.line_of_sight_many", timed(lambda k: line_of_sight_many(p, e, env.map), seconds)),
           ("range scan, 2048 x 16 rays",
            timed(lambda k: obs_mod.scan_soa(pn, env._observer.soa, 1.0, rays), seconds),
            "visibility.RayCaster", timed(lambda k: caster(pn), seconds))]
    return out


def print_decisions(args: argparse.Namespace) -> None:
    """The decisions/s table of the batched policies (`--policies`, `--decision-b`)."""
    chosen = BUILTIN if args.policies is None else {
        "pursuer": [n for n in args.policies if n not in BUILTIN["evader"] or n == "random"],
        "evader": [n for n in args.policies if n in BUILTIN["evader"] and n != "random"]}
    b = args.decision_b
    print(f"\ndecisions/s of batched policies at B = {b} (one run of {args.seconds} s each) beside the "
          f"scalar policy on the same states, per wall second and per CPU second of this process ({load()})")
    print(f"{'policy':<16} {'agent':<10} {'map':<8} {'batched':>12} {'per CPU s':>12} {'scalar':>9} "
          f"{'per CPU s':>10} {'gain':>7}  form")
    for name, agent, m, (bw, bc, sw, sc), vec in decisions(chosen, b, args.seconds):
        form = "vectorised" if vec else "scalar loop (fallback)"
        print(f"{name:<16} {agent:<10} {m:<8} {bw:>12,.0f} {bc:>12,.0f} {sw:>9,.0f} {sc:>10,.0f} "
              f"{bw / sw:>6.1f}x  {form}")
    print(f"({load()} at the end; gain: batched / scalar per wall second, same run)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 64, 1024, 4096])
    parser.add_argument("--maps", nargs="+", default=["corner", "pillars"])
    parser.add_argument("--seconds", type=float, default=1.5, help="timed seconds per run")
    parser.add_argument("--rounds", type=int, default=2, help="interleaved rounds (best counts)")
    parser.add_argument("--opponent", nargs="*", default=[],
                        help="batched pursuers for extra columns (env-steps/s with that pursuer deciding)")
    parser.add_argument("--policies", nargs="*", default=None,
                        help="batched policies for the decisions/s table (default: every built-in; none: skip)")
    parser.add_argument("--decision-b", type=int, default=1024, help="worlds B of the decisions/s table")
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
            for name in args.opponent:
                runners[(f"with {name}", m, b)] = BatchRunner(b, m, name)
    if has_vmas:
        for b in args.sizes:
            runners[("vmas", "simple_tag", b)] = VmasRunner(b)
    best: dict[tuple[str, str, int], float] = {}
    for _ in range(args.rounds):
        for key, r in runners.items():
            rate = timed(r.step, args.seconds) * r.b
            best[key] = max(best.get(key, 0.0), rate)
    print(f"machine: {machine()}; {load()}")
    print(f"env-steps/s (best of {args.rounds} interleaved rounds of {args.seconds} s; random actions)")
    head = f"{'map':<8} {'B':>5}  {'batch':>10}  {'vs scalar':>9}  {'VMAS simple_tag':>15}  {'vs VMAS':>7}"
    for name in args.opponent:
        head += f"  {'with ' + name:>18}"
    print(head)
    for m in args.maps:
        scalar = best[("scalar", m, 1)]
        for b in args.sizes:
            rate = best[("batch", m, b)]
            vm = best.get(("vmas", "simple_tag", b))
            row = (f"{m:<8} {b:>5}  {rate:>10,.0f}  {rate / scalar:>8.1f}x  "
                   f"{(f'{vm:,.0f}' if vm else '-'):>15}  {(f'{rate / vm:.1f}x' if vm else '-'):>7}")
            for name in args.opponent:
                row += f"  {best[(f'with {name}', m, b)]:>18,.0f}"
            print(row)
        print(f"{m:<8} {'scalar':>5}  {scalar:>10,.0f}  (TrackingEnv, one world)")
    if args.policies is None or args.policies:
        print_decisions(args)
    if not args.no_kernels:
        print("\nkernels at B = 1024 on pillars (calls/s): numba vs the numpy form of the scalar env")
        for name, nb, np_name, npy in kernels(args.seconds):
            print(f"  {name:<28} numba {nb:>9,.0f}   {np_name:<30} {npy:>9,.0f}   ({nb / npy:.1f}x)")


if __name__ == "__main__":
    main()
