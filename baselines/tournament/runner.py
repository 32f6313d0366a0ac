"""Runs a tournament: plan the missing episodes, play them on local workers, stream rows.

Every matchup on a map plays the same seeds from the same start positions
(`vistrack.policies.play.sample_starts`, drawn once per map in the main process; on a
corner map with starts="finite", per seed the first of its deterministic redraws whose
T* is finite, `finite_starts`), so matchups are paired comparisons. The work is split into tasks of a few seeds of one
matchup on one map; each task builds its own env and fresh policies inside the worker
(`play()` does), so a result depends only on (matchup, map, seed), never on which
worker ran it or in which order: a resumed run reproduces an uninterrupted one row for
row. Workers are processes of the "forkserver" start method where the platform has it,
else "spawn" (never "fork", unsafe in a process that may hold threads, e.g. torch's); one worker runs
in-process. Each finished task's rows are written and flushed at once by the main
process, which alone owns the results file.

Row fields (one JSON object per episode): config_hash, pursuer, evader, map, seed,
start {agent: [x, y]}, steps, tracking_time (s), winner ("evader" | "pursuer"),
broke_at ([x, y] | null), and on corner maps t_star (s; the string "inf" when the
pursuer can track forever) and ratio = tracking_time / min(T*, horizon); both null on
other maps.
"""

from __future__ import annotations

import math
import multiprocessing as mp
import os
import random
import signal
import sys
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from vistrack.baselines.tournament import maps as map_api
from vistrack.baselines.tournament.config import MapSpec, TournamentConfig
from vistrack.baselines.tournament.store import Key, ResultsStore

PURSUER, EVADER = "pursuer_0", "evader_0"
Starts = dict[int, dict[str, tuple[float, float]]]


@dataclass(frozen=True)
class Task:
    """A few seeded episodes of one matchup on one map (picklable; run by `run_task`)."""

    map_label: str
    pursuer: str
    evader: str
    seeds: tuple[int, ...]
    env_kwargs: dict[str, Any]
    starts: Starts
    lineup: dict[str, str]  # agent id -> registry name or resolved model path


_THREAD_VARS = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")


def _init_worker() -> None:
    # One BLAS/torch thread per worker process: the workers already fill the cores.
    for var in _THREAD_VARS:
        os.environ[var] = "1"
    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
    # Ctrl-C reaches the whole process group: the main process alone handles it (it stops
    # the pool; finished rows are already written).
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _limit_torch_threads() -> None:
    torch = sys.modules.get("torch")
    if torch is not None and torch.get_num_threads() != 1:
        torch.set_num_threads(1)


def iter_task(task: Task) -> Iterator[dict[str, Any]]:
    """Play a task's episodes, yielding one row (without config hash and T*) per episode."""
    from vistrack.policies.play import play

    try:
        for res in play(task.lineup, task.seeds,
                        env_kwargs=task.env_kwargs, starts=task.starts):
            _limit_torch_threads()
            row = res.to_row()
            row.pop("trajectory", None)
            yield {"pursuer": task.pursuer, "evader": task.evader, "map": task.map_label, **row}
    except Exception as exc:
        raise RuntimeError(f"{task.pursuer} vs {task.evader} on {task.map_label!r}, seeds "
                           f"{list(task.seeds)}: {type(exc).__name__}: {exc}") from exc


Done = tuple[list[dict[str, Any]], float]
"""A finished piece of work: its rows and the CPU seconds its process spent on them."""


def run_task(task: Task) -> Done:
    """All rows of a task and their CPU time (what a worker process sends back)."""
    t0 = time.process_time()
    rows = list(iter_task(task))
    return rows, time.process_time() - t0


@dataclass(frozen=True)
class MapRun:
    """One map made ready: its built map, env kwargs, start positions and T* per seed."""

    spec: MapSpec
    env_kwargs: dict[str, Any]
    starts: Starts
    t_star: dict[int, float] | None  # None off corner maps


def map_env_kwargs(cfg: TournamentConfig, spec: MapSpec) -> dict[str, Any]:
    """TrackingEnv kwargs of one map of the tournament (the built map object included)."""
    return {**cfg.env_kwargs(), "map": map_api.build(spec.source, spec.params)}


def prepare_map(cfg: TournamentConfig, spec: MapSpec) -> MapRun:
    """Build a map, draw the shared start positions of every seed and solve T* on corner maps."""
    from vistrack.policies.play import finite_starts, sample_starts

    env_kwargs = map_env_kwargs(cfg, spec)
    wedge = map_api.corner_wedge(env_kwargs["map"])
    if wedge is None:
        return MapRun(spec, env_kwargs, sample_starts(env_kwargs, cfg.seeds), None)
    from vistrack.policies.corner import solve

    def t_star(st: Any) -> float:
        return float(solve(st[PURSUER], st[EVADER], wedge_angle=wedge, v_p=cfg.v_p, v_e=cfg.v_e).time)

    if spec.starts == "finite":
        starts, times = finite_starts(env_kwargs, cfg.seeds, t_star)
    else:
        starts = sample_starts(env_kwargs, cfg.seeds)
        times = {s: t_star(st) for s, st in starts.items()}
    return MapRun(spec, env_kwargs, starts, times)


def add_t_star(row: dict[str, Any], run: MapRun, horizon: float) -> dict[str, Any]:
    """Row + t_star and ratio (see the module docstring)."""
    if run.t_star is None:
        return {**row, "t_star": None, "ratio": None}
    t = run.t_star[int(row["seed"])]
    ratio = float(row["tracking_time"]) / min(t, horizon) if t > 0 else None
    return {**row, "t_star": "inf" if math.isinf(t) else t, "ratio": ratio}


def preflight(cfg: TournamentConfig, runs: Iterable[MapRun], needed: set[tuple[str, str, str]]) -> list[str]:
    """Build every needed (policy, map) pair and let it act once, before any episode runs.

    Returns:
        Warnings: learned policies (those with a sidecar `meta`) trained at another dt or
        other speeds than the tournament plays (they still play).

    Raises:
        ValueError: naming the policy and map when a policy cannot play a map.
    """
    from vistrack.envs.tracking import TrackingEnv
    from vistrack.policies import registry

    warnings: dict[str, str] = {}
    for run in runs:
        wanted = sorted({(agent, name) for (label, agent, name) in needed if label == run.spec.label})
        if not wanted:
            continue
        env = TrackingEnv(**run.env_kwargs)
        seed = cfg.seeds[0]
        obs, _ = env.reset(seed=seed, options=run.starts[seed])
        state = env.world_state()
        for agent, name in wanted:
            try:
                policy = registry.make(name, agent)
                policy.reset(seed)
                policy.act(obs[agent], state)
            except (ValueError, NotImplementedError) as exc:
                raise ValueError(
                    f"{agent.split('_')[0]} policy {name!r} cannot play map {run.spec.label!r}: {exc} "
                    f"(restrict it to some maps in the config: {{name = {name!r}, maps = [...]}})") from None
            meta = getattr(policy, "meta", None) or {}
            trained = {k: meta.get(k, meta.get("env_kwargs", {}).get(k)) for k in ("dt", "v_p", "v_e")}
            played = {"dt": cfg.dt, "v_p": cfg.v_p, "v_e": cfg.v_e}
            diff = [f"{k} {trained[k]:g} (here {played[k]:g})" for k in played
                    if isinstance(trained[k], int | float) and not math.isclose(trained[k], played[k])]
            if diff:
                warnings[name] = f"learned policy {name!r} was trained at {', '.join(diff)}"
        env.close()
    return sorted(warnings.values())


def plan(cfg: TournamentConfig, runs: dict[str, MapRun], done: Callable[[Key], bool], *,
         workers: int) -> list[Task]:
    """Tasks for every episode not yet done, shuffled (fixed seed) for an even ETA."""
    todo = [(m.label, p, e) for m in cfg.maps for p, e in cfg.matchups(m)]
    missing = {k: [s for s in cfg.seeds if not done((k[1], k[2], k[0], s))] for k in todo}
    total = sum(map(len, missing.values()))
    sources = cfg.sources()
    chunk = max(1, min(8, math.ceil(total / max(1, 4 * workers))))
    tasks = []
    for (label, p, e), seeds in missing.items():
        run = runs[label]
        for i in range(0, len(seeds), chunk):
            part = tuple(seeds[i:i + chunk])
            lineup = {PURSUER: sources[("pursuer", p)], EVADER: sources[("evader", e)]}
            tasks.append(Task(label, p, e, part, run.env_kwargs, {s: run.starts[s] for s in part}, lineup))
    random.Random(0).shuffle(tasks)
    return tasks


def _context() -> mp.context.BaseContext:
    if "forkserver" not in mp.get_all_start_methods():
        return mp.get_context("spawn")
    ctx = mp.get_context("forkserver")
    # The fork server inherits this environment when it starts (numpy reads the thread
    # variables at import, before any worker initializer runs).
    for var in _THREAD_VARS:
        os.environ.setdefault(var, "1")
    # The fork server imports the env and play() once; workers fork from it already loaded.
    # (No effect once this process's fork server runs: it is started once and then reused.)
    ctx.set_forkserver_preload(["vistrack.policies.play", "vistrack.policies.builtin", "vistrack.envs.tracking",
                                "vistrack.baselines.tournament.runner"])
    return ctx


def execute_local(tasks: list[Task], workers: int) -> Iterator[Done]:
    """Rows as they finish: in-process for one worker (row by row), else a process pool (per task)."""
    if workers <= 1 or len(tasks) <= 1:
        for t in tasks:
            t0 = time.process_time()
            for row in iter_task(t):
                yield [row], time.process_time() - t0
                t0 = time.process_time()
        return
    ctx = _context()
    with ctx.Pool(min(workers, len(tasks)), initializer=_init_worker) as pool:
        yield from pool.imap_unordered(run_task, tasks)


@dataclass(frozen=True)
class RunSummary:
    """What a call to `run_tournament` did."""

    out: Path
    total: int
    resumed: int
    played: int
    wall_s: float = 0.0
    cpu_s: float = 0.0  # CPU seconds the episodes took in their (worker) processes


def run_tournament(cfg: TournamentConfig, out: str | os.PathLike[str], *, workers: int | None = None,
                   backend: str = "local", progress: bool = True,
                   on_row: Callable[[dict[str, Any]], None] | None = None) -> RunSummary:
    """Play every missing episode of `cfg` into `out`/results.jsonl.

    Args:
        cfg: a validated config.
        out: output folder; results already there (of the same config hash) are kept.
        workers: worker count (default: the config's, 0 = every core).
        backend: "local" (process pool) or "ray" (vistrack.baselines.tournament.ray_backend).
        progress: show a tqdm bar with ETA on stderr.
        on_row: called with each row after it is written (tests use it to interrupt a run).

    Raises:
        ValueError: results of another config in `out`, a policy that cannot play a map.
    """
    from tqdm import tqdm

    if backend not in ("local", "ray"):
        raise ValueError(f"backend must be 'local' or 'ray', got {backend!r}")
    n_workers = workers if workers is not None and workers > 0 else cfg.n_workers()
    t0 = time.perf_counter()
    store = ResultsStore(out, cfg.hash, cfg.identity())
    try:
        runs = {m.label: prepare_map(cfg, m) for m in cfg.maps}
        total = sum(len(cfg.matchups(m)) for m in cfg.maps) * len(cfg.seeds)
        resumed = len(store)
        tasks = plan(cfg, runs, store.__contains__, workers=n_workers)
        needed = {(t.map_label, a, n) for t in tasks for a, n in t.lineup.items()}
        for warning in preflight(cfg, runs.values(), needed):
            print(f"warning: {warning}", file=sys.stderr)
        if backend == "ray":
            from vistrack.baselines.tournament.ray_backend import execute_ray

            results: Iterator[Done] = execute_ray(tasks)
        else:
            results = execute_local(tasks, n_workers)
        played, cpu = 0, 0.0
        with tqdm(total=total, initial=resumed, desc="tournament", unit="ep", file=sys.stderr,
                  disable=not progress, dynamic_ncols=True) as bar:
            for rows, cpu_s in results:
                cpu += cpu_s
                for row in rows:
                    row = add_t_star(row, runs[row["map"]], cfg.horizon)
                    store.append(row)
                    played += 1
                    bar.update(1)
                    if on_row is not None:
                        on_row(row)
    finally:
        store.close()
    return RunSummary(Path(out), total, resumed, played, time.perf_counter() - t0, cpu)
