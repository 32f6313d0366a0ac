"""Optional Ray backend: the same tasks as the local pool, run as Ray tasks.

Install with the `ray` extra (``pip install -e ".[ray]"``). `execute_ray` connects to
the cluster named by the RAY_ADDRESS environment variable (``ray start --head`` on one
machine, ``ray start --address=HEAD:6379`` on the others) or, without it, starts a
local Ray instance. Every node needs vistrack installed. Tasks return their rows to
the driver, which alone writes the results file, so the file, the resume logic and the
leaderboard are exactly those of a local run (`vistrack tournament --backend ray`).
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from typing import Any

from vistrack.baselines.tournament.workers import Done, Task, run_task


def _ray() -> Any:
    try:
        import ray
    except ImportError:
        raise ValueError("the ray backend needs Ray: pip install 'vistrack[ray]'") from None
    return ray


def execute_ray(tasks: list[Task], *, address: str | None = None,
                num_cpus: int | None = None) -> Iterator[Done]:
    """Rows (and CPU s) of each task as it finishes on the Ray cluster (started locally if none is named).

    Args:
        tasks: tasks from `runner.plan`.
        address: cluster address (default: RAY_ADDRESS, else a new local instance).
        num_cpus: CPUs of a new local instance (default: all).
    """
    ray = _ray()
    started = False
    if not ray.is_initialized():
        address = address or os.environ.get("RAY_ADDRESS")
        kwargs: dict[str, Any] = {"address": address} if address else {"num_cpus": num_cpus}
        ray.init(include_dashboard=False, log_to_driver=False,
                 runtime_env={"env_vars": {"OMP_NUM_THREADS": "1", "SDL_VIDEODRIVER": "dummy"}}, **kwargs)
        started = True
    remote = ray.remote(num_cpus=1)(run_task)
    pending = [remote.remote(t) for t in tasks]
    try:
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            yield ray.get(done[0])
    finally:
        for ref in pending:
            ray.cancel(ref, force=True)
        if started:
            ray.shutdown()
