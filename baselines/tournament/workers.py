"""Tournament workers: a task (a few seeds of one matchup on one map), how a worker plays it,
and the local process pool that runs tasks ("forkserver" where the platform has it, else
"spawn"; never "fork", unsafe in a process that may hold threads, e.g. torch's).

A task builds its own env and fresh policies (`play()` does, or `play_batch()` for a batch task:
the same rows), so a result depends only on (matchup, map, seed). Used by `runner` (local) and
`ray_backend` (Ray).
"""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

from vistrack.envs.errors import InputError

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
    batch: bool = False     # play the seeds as one batch (`vistrack.policies.play_batch`): same rows
    keep: int = 0           # batch tasks: record this many most telling episodes (`telling`) for the GIFs
    t_star: dict[int, float] | None = None  # per seed on corner maps (the telling order's ratio)
    horizon: float = 0.0    # s (the ratio's min(T*, horizon))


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
    from vistrack.policies.play_batch import play_batch

    try:
        recs: list[Any] | None = [] if task.batch and task.keep > 0 else None
        results = play_batch(task.lineup, task.seeds, env_kwargs=task.env_kwargs, starts=task.starts,
                             recordings=recs) \
            if task.batch else play(task.lineup, task.seeds, env_kwargs=task.env_kwargs, starts=task.starts)
        rows = []
        for res in results:
            _limit_torch_threads()
            row = res.to_row()
            row.pop("trajectory", None)
            rows.append({"pursuer": task.pursuer, "evader": task.evader, "map": task.map_label, **row})
        if recs is not None:
            _attach_recordings(task, rows, recs)
        yield from rows
    except InputError as exc:  # bad input met in a worker (e.g. a model file missing on a Ray node)
        raise InputError(f"{task.pursuer} vs {task.evader} on {task.map_label!r}, seeds {list(task.seeds)}: "
                         f"{exc}") from exc
    except Exception as exc:
        raise RuntimeError(f"{task.pursuer} vs {task.evader} on {task.map_label!r}, seeds "
                           f"{list(task.seeds)}: {type(exc).__name__}: {exc}") from exc


RECORDING = "_recording"
"""Row key of a kept recording ((positions, seen) arrays): the main process takes it out of the row
and writes it beside the results (`recordings`); it never reaches results.jsonl."""


def _attach_recordings(task: Task, rows: list[dict[str, Any]], recs: list[Any]) -> None:
    """Attach the recordings of the task's `keep` most telling episodes to their rows."""
    from vistrack.baselines.tournament.telling import ratio, telling

    scored = [{**r, "ratio": ratio(r["tracking_time"], None if task.t_star is None else task.t_star[int(r["seed"])],
                                   task.horizon), "_i": i} for i, r in enumerate(rows)]
    for row, _ in telling(scored, task.keep):
        rec = recs[row["_i"]]
        rows[row["_i"]][RECORDING] = (rec.positions, rec.seen)


Done = tuple[list[dict[str, Any]], float]
"""A finished piece of work: its rows and the CPU seconds its process spent on them."""


def run_task(task: Task) -> Done:
    """All rows of a task and their CPU time (what a worker process sends back)."""
    t0 = time.process_time()
    rows = list(iter_task(task))
    return rows, time.process_time() - t0



def pool_context() -> mp.context.BaseContext:
    """The start method of every process pool of vistrack: "forkserver" where the platform has
    it, else "spawn" (never "fork": unsafe once torch's threads exist)."""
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
                                "vistrack.baselines.tournament.workers"])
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
    ctx = pool_context()
    with ctx.Pool(min(workers, len(tasks)), initializer=_init_worker) as pool:
        yield from pool.imap_unordered(run_task, tasks)
