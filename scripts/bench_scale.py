"""Costs against map size: the scalar and batched envs, line of sight, range scans and nearest
corners on random maps of 5, 50 and 500 obstacles, through the spatial index and through the brute
force (the peer), measured in the same run.

Maps: the built-in `random` map with `n_obstacles` = n (a 20 m room up to 20 obstacles, then
20 sqrt(n / 20) m at the same density; the vertex count is printed). Two paths per map, built in
`vistrack.envs.spatial.index_mode`: "index" ("auto", what the envs use: the grids on maps above
the thresholds) and "brute" (every edge, every ray-segment pair, every corner; pymunk's broad phase
in the scalar env, a scan of every box in the batch). Measured, rounds interleaved so that both
paths see the same machine load, the best round counting:

* scalar `TrackingEnv` steps/s and `BatchTrackingEnv` env-steps/s at B worlds (random actions from
  a pool; finished episodes reset inside the timed loop, as training sees them);
* the queries alone, on positions from an episode run: `line_of_sight` (the scalar env's query per
  step), the batch's sight on B segments, the range scan of 2 origins (one scalar step) and of 2 B
  origins (one batch step), the nearest corners of 2 B positions;
* the bytes of every precomputed structure on each map.

`--policies NAME ...` adds the policies' costs: the setup (`vistrack.policies.prepare`: the map's
corners, grid and compiled kernels, in a fresh process and for the same map loaded again), and CPU ms
per `act(None, state)` of each registered policy on 8 env starts of each map: the slowest decision
and the mean of a first pass that starts with no corner-game table node solved (it solves every node
it meets), the steady mean (best of two later passes), beside the brute-force peer (the policies'
numpy queries over every vertex and edge) up to `--brute-policies-up-to` obstacles and one whole
table's build (what meeting a new wedge bin cost before), and the peak memory each policy adds in a
fresh process on the biggest map.

    python scripts/bench_scale.py --obstacles 5 50 500 --batch 1024 --seconds 1.5
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from benchtools import load, machine, timed


class Setup:
    """One map on one path: a scalar env, a batched env, query inputs."""

    def __init__(self, n_obstacles: int, mode: str, b: int, seed: int) -> None:
        from vistrack.envs import spatial
        from vistrack.envs.batch import BatchTrackingEnv
        from vistrack.envs.tracking import TrackingEnv

        kwargs = dict(map="random", map_seed=seed, n_obstacles=n_obstacles)
        with spatial.index_mode(mode):
            self.scalar = TrackingEnv(**kwargs)
            self.batch = BatchTrackingEnv(b, **kwargs)
        self.b = b
        self.mode = mode
        rng = np.random.default_rng(seed)
        ids = self.scalar.possible_agents
        self.pool = [{a: rng.uniform(-1, 1, 2).astype(np.float32) for a in ids} for _ in range(1024)]
        self.bpool = [{a: rng.uniform(-1, 1, (b, 2)).astype(np.float32) for a in ids} for _ in range(8)]
        self.scalar.reset(seed=seed)
        self.batch.reset(seed=seed)
        # query inputs: positions of an episode run (sight mostly clear, as in play, and its breaks)
        pos = []
        for k in range(max(2 * b, 2000)):
            if not self.scalar.agents:
                self.scalar.reset()
            self.scalar.step(self.pool[k & 1023])
            pos.append(self.scalar._world.positions.copy())
        self.pos = np.array(pos)                                  # (K, 2, 2)
        self.scalar.reset(seed=seed)

    def scalar_step(self, k: int) -> None:
        self.scalar.step(self.pool[k & 1023])
        if not self.scalar.agents:
            self.scalar.reset()

    def batch_step(self, k: int) -> None:
        self.batch.step(self.bpool[k & 7])

    def queries(self, seconds: float) -> dict[str, float]:
        """Microseconds per query of each kind."""
        from vistrack.envs.visibility import line_of_sight

        occ, obs = self.scalar.map.occluders, self.scalar._observer
        p, e = self.pos[:, 0], self.pos[:, 1]
        k_all = len(p)
        pn = self.pos[:self.b].reshape(-1, 2) * obs._inv          # 2 B origins
        sight = self.batch._sight
        out = {"los": 1e6 / timed(lambda k: line_of_sight(p[k % k_all], e[k % k_all], occ), seconds),
               "sight_b": 1e6 / timed(lambda k: sight.sees(p[:self.b], e[:self.b]), seconds),
               "scan_2": 1e6 / timed(lambda k: obs._rays(pn[2 * (k % self.b):2 * (k % self.b) + 2]), seconds),
               "scan_2b": 1e6 / timed(lambda k: self.batch._observer.observe(
                   self.pos[:self.b], np.zeros_like(self.pos[:self.b]),
                   np.ones((self.b, 2, 2), dtype=bool), np.zeros(self.b)), seconds),
               "corners_2b": 1e6 / timed(lambda k: obs.nearest_corners(pn), seconds)}
        return out

    def indexed(self) -> tuple[bool, bool]:
        """Whether the scalar env and the batched env use any index here."""
        sc, obs = self.scalar, self.scalar._observer
        ba = self.batch
        return (sc.map.occluders.index or bool(obs._rays and obs._rays.index) or obs.corner_index,
                ba._sight.index or ba._observer.ray_index or ba._observer.corner_index or ba._motion.index)

    def nbytes(self) -> dict[str, int]:
        occ = self.scalar.map.occluders
        grids = sum(g.nbytes for g in occ._grids) if occ._grids is not None else 0  # built where used
        return {"sight edges": occ.nbytes - grids, "sight grids": grids,
                "scan table": self.scalar._observer._rays.table.nbytes,
                "scan grid": self.batch._observer.grids[0].nbytes,
                "corner grid": self.batch._observer.grids[1].nbytes,
                "broad-phase grid": self.batch._motion.grid.nbytes}


def _fresh_tables() -> None:
    """Forget every corner-game table node solved so far (the next decisions meet them anew)."""
    from vistrack.policies.corner import table

    table._STACKS.clear()
    table._TABLES.clear()


def decision_ms(name: str, setup: Setup, states: int, repeats: int) -> tuple[float, float, float, int]:
    """CPU ms per decision of registered policy `name` on `states` env starts: (the worst decision of
    the first pass, its mean, the steady mean (best of `repeats` later passes)) and the table nodes
    the first pass solved. The first pass starts with no corner-game table node solved
    (`_fresh_tables`), so it pays for every node it meets; the map's corners, grid and kernels are
    prepared before (`vistrack.policies.prepare`, timed apart: `setup_ms`). The map's corners are
    built in the setup's index mode (the brute setup: every vertex against every edge, in numpy)."""
    from vistrack.envs import spatial
    from vistrack.policies.corner import table
    from vistrack.policies.prepare import prepare
    from vistrack.policies.registry import entries, make

    entry = next(e for e in entries() if e.name == name)
    env = setup.scalar
    with spatial.index_mode(setup.mode):
        prepare(env.map)
    sts = []
    for k in range(states):
        env.reset(seed=100 + k)
        sts.append(env.world_state())
    env.reset(seed=0)
    pol = make(name, f"{entry.role}_0")
    _fresh_tables()
    passes, worst = [], 0.0
    for r in range(repeats + 1):
        t = time.process_time()
        for s in sts:
            t0 = time.process_time()
            pol.act(None, s)
            worst = max(worst, time.process_time() - t0) if r == 0 else worst
        passes.append((time.process_time() - t) / len(sts) * 1e3)
        if r == 0:
            nodes = sum(st.nodes_solved for st in table._STACKS.values()) + sum(
                t.stack.nodes_solved for t in table._TABLES.values())
    return worst * 1e3, passes[0], min(passes[1:]), nodes


_SETUP_PROBE = """
import sys, time
from vistrack.envs.tracking import TrackingEnv
env = TrackingEnv(map="random", map_seed=int(sys.argv[2]), n_obstacles=int(sys.argv[1]))
t = time.process_time()
from vistrack.policies.prepare import prepare
prepare(env.map)
cold = time.process_time() - t
again = TrackingEnv(map="random", map_seed=int(sys.argv[2]), n_obstacles=int(sys.argv[1])).map
t = time.process_time()
prepare(again)
print(cold * 1e3, (time.process_time() - t) * 1e3)
"""


def setup_ms(n: int, seed: int) -> tuple[float, float]:
    """CPU ms of `prepare` on the map of `n` obstacles in a fresh process (imports, the corners and
    grid, numba loading the kernels from its on-disk cache), and of preparing the same map loaded
    again in that process (a new env, as each tournament task makes: the corners are found by content)."""
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-c", _SETUP_PROBE, str(n), str(seed)], check=True,
                         capture_output=True, text=True).stdout.split()
    return float(out[0]), float(out[1])


def whole_table_ms() -> float:
    """CPU ms to build one whole corner-game table (`CornerTable.build`, 66k nodes): what a decision
    meeting a new 2 degree bin paid before the tables were solved node by node (the peer)."""
    from vistrack.policies.corner.table import CornerTable

    CornerTable.build(1.0, 0.8)  # kernels loaded
    t = time.process_time()
    CornerTable.build(1.3, 0.8)
    return (time.process_time() - t) * 1e3


_MEMORY_PROBE = """
import os, resource, sys
from vistrack.envs.tracking import TrackingEnv
from vistrack.policies.registry import entries, make
env = TrackingEnv(map="random", map_seed=int(sys.argv[2]), n_obstacles=int(sys.argv[1]))
sts = []
for k in range(8):
    env.reset(seed=100 + k)
    sts.append(env.world_state())
def resident():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20
peak, now = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, resident()
entry = next(e for e in entries() if e.name == sys.argv[3])
pol = make(sys.argv[3], entry.role + "_0")
for _ in range(3):
    for s in sts:
        pol.act(None, s)
print(resident() - now, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024 - peak)
"""


def policy_memory(name: str, n: int, seed: int) -> tuple[float, float]:
    """MB of resident memory that policy `name` adds, in a fresh process, to a scalar env on the map of
    `n` obstacles (8 starts, 3 passes; the corners, grid, kernels and table nodes it builds included),
    and how much it raises the process's peak RSS (0: below the env's own build peak). Linux."""
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-c", _MEMORY_PROBE, str(n), str(seed), name], check=True,
                         capture_output=True, text=True).stdout.split()
    return float(out[0]), float(out[1])


def policy_table(args: argparse.Namespace, setups: dict[tuple[int, str], Setup]) -> None:
    """Decision times against obstacle count: index (first, steady) beside the brute force; setup."""
    big = max(args.obstacles)
    peer = whole_table_ms()
    print("\nsetup (CPU ms of vistrack.policies.prepare: the corners, their grid and the compiled kernels; "
          "no corner-game table is built): fresh process / the same map loaded again in it")
    for n in args.obstacles:
        cold, again = setup_ms(n, args.seed)
        print(f"  {n} obstacles: {cold:,.0f} / {again:,.1f}")
    print(f"\ndecision time (CPU ms per act on 8 env starts, after the setup; worst = the slowest decision of the "
          "first pass, which starts with no table node solved, first = that pass's mean, steady = the mean of "
          f"the best of 2 later passes; brute = the numpy brute force, steady, run up to {args.brute_policies_up_to} "
          f"obstacles; nodes = table nodes the first pass solved), and the resident memory each policy adds, in a "
          f"fresh process, to a scalar env on the {big}-obstacle map (in brackets: what it adds to the peak RSS). Peer: one whole table "
          f"(CornerTable.build, what a decision meeting a new 2 degree bin paid before): {peer:,.0f} ms")
    print("| policy | " + " | ".join(f"{n} obstacles: worst / first / steady / brute (nodes)" for n in args.obstacles)
          + f" | memory at {big} obstacles, MB (peak) |")
    print("|---|" + "---|" * (len(args.obstacles) + 1))
    for p in args.policies:
        cells = []
        for n in args.obstacles:
            worst, first, steady, nodes = decision_ms(p, setups[(n, "auto")], 8, 2)
            brute = (f"{decision_ms(p, setups[(n, 'brute')], 8, 2)[2]:.2f}"
                     if n <= args.brute_policies_up_to else "-")
            cells.append(f"{worst:.1f} / {first:.2f} / {steady:.2f} / {brute} ({nodes:,})")
        added, peak = policy_memory(p, big, args.seed)
        print(f"| {p} | " + " | ".join(cells) + f" | {added:,.0f} ({peak:,.0f}) |", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--obstacles", type=int, nargs="+", default=[5, 50, 500])
    ap.add_argument("--batch", type=int, default=1024, help="worlds B of the batched env")
    ap.add_argument("--seconds", type=float, default=1.5, help="timed seconds per measurement")
    ap.add_argument("--rounds", type=int, default=3, help="interleaved rounds (the best counts)")
    ap.add_argument("--seed", type=int, default=0, help="map seed")
    ap.add_argument("--policies", nargs="*", default=[],
                    help="registered policies to time (decision-time table), e.g. corner field-distance field-time "
                         "max-min-escape tangent to-corner waypoints greedy")
    ap.add_argument("--brute-policies-up-to", type=int, default=50,
                    help="time the policies' brute-force peer on maps up to this many obstacles")
    args = ap.parse_args()
    if any(n < 0 for n in args.obstacles) or args.batch < 1 or args.seconds <= 0 or args.rounds < 1:
        ap.error("--obstacles >= 0, --batch >= 1, --seconds > 0, --rounds >= 1")

    modes = ("auto", "brute")
    setups: dict[tuple[int, str], Setup] = {}
    for n in args.obstacles:
        for mode in modes:
            print(f"building: {n} obstacles, {mode} ...", flush=True)
            setups[(n, mode)] = Setup(n, mode, args.batch, args.seed)
    best: dict[tuple[int, str, str], float] = {}
    for r in range(args.rounds):
        for (n, mode), s in setups.items():
            print(f"round {r + 1}/{args.rounds}: {n} obstacles, {mode}", flush=True)
            got = {"scalar": timed(s.scalar_step, args.seconds),
                   "batch": timed(s.batch_step, args.seconds) * args.batch,
                   **{k: -v for k, v in s.queries(args.seconds).items()}}  # negated: max = fastest
            for k, v in got.items():
                best[(n, mode, k)] = max(best.get((n, mode, k), -np.inf), v)
    report(args, setups, best)


def report(args: argparse.Namespace, setups: dict[tuple[int, str], Setup],
           best: dict[tuple[int, str, str], float]) -> None:
    b = args.batch
    print(f"\nmachine: {machine()}; {load()}")
    print(f"best of {args.rounds} interleaved rounds of {args.seconds} s; index = the envs' default "
          f"(spatial.index_mode('auto')), brute = every edge, pair and corner (the peer); "
          f"'same code': no index is used on that map (below the thresholds), the ratio is noise\n")
    head = ("| obstacles | vertices | room (m) | scalar steps/s: index | brute | gain "
            f"| batch B={b} env-steps/s: index | brute | gain |")
    print(head)
    print("|" + "---|" * (head.count("|") - 1))
    for n in args.obstacles:
        s = setups[(n, "auto")]
        verts = sum(len(p) for p in s.scalar.map.obstacles)
        room = s.scalar.map.bounds[2] - s.scalar.map.bounds[0]
        sc, scb = best[(n, "auto", "scalar")], best[(n, "brute", "scalar")]
        ba, bab = best[(n, "auto", "batch")], best[(n, "brute", "batch")]
        on = s.indexed()
        gain = [f"{x / y:.1f}x" + ("" if used else " (same code)") for x, y, used in ((sc, scb, on[0]), (ba, bab, on[1]))]
        row = (f"| {n} | {verts:,} | {room:.0f} | {sc:,.0f} | {scb:,.0f} | {gain[0]} "
               f"| {ba:,.0f} | {bab:,.0f} | {gain[1]} |")
        print(row)
    print("\nqueries alone (us per call; index / brute):")
    names = {"los": "line_of_sight, 1 segment (scalar env)", "sight_b": f"batch sight, {b} segments",
             "scan_2": "range scan, 2 origins x 16 rays (scalar env)",
             "scan_2b": f"batch observations, {2 * b} agents (scan + corners)",
             "corners_2b": f"nearest 4 corners, {2 * b} positions (scalar Observer)"}
    print("| query | " + " | ".join(f"{n} obstacles" for n in args.obstacles) + " |")
    print("|---|" + "---|" * len(args.obstacles))
    for key, label in names.items():
        cells = [f"{-best[(n, 'auto', key)]:,.1f} / {-best[(n, 'brute', key)]:,.1f}" for n in args.obstacles]
        print(f"| {label} | " + " | ".join(cells) + " |")
    if args.policies:
        policy_table(args, setups)
    print("\nprecomputed structures (bytes; index path / brute path):")
    for n in args.obstacles:
        idx, bru = setups[(n, "auto")].nbytes(), setups[(n, "brute")].nbytes()
        parts = ", ".join(f"{k} {idx[k]:,} / {bru[k]:,}" for k in idx)
        print(f"  {n} obstacles: {parts}; total {sum(idx.values()):,} / {sum(bru.values()):,}")


if __name__ == "__main__":
    main()
