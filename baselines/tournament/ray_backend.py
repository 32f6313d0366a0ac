"""Optional Ray backend: the same tasks as the local pool, run as Ray tasks.

Install with the `ray` extra (``pip install -e ".[ray]"``; the `test` extra has it too).
`execute_ray` connects to the cluster named by the RAY_ADDRESS environment variable
(``ray start --head`` on one machine, ``ray start --address=HEAD:6379`` on the others) or,
without it, starts a local Ray instance. Every node needs vistrack installed (and the model
and map files of the config at the same paths). Tasks return their rows to the driver, which
alone writes the results file, so the file, the resume logic and the leaderboard are exactly
those of a local run (`vistrack tournament --backend ray`).

Failures: a task lost with its node or worker process is run again by Ray, up to
`TASK_RETRIES` times, on the nodes left (an episode depends only on its matchup, map and
seed, so a re-run gives the same rows, and the driver writes a task's rows once, when its
result arrives). When Ray gives up (retries spent, no node left), `execute_ray` raises
`ClusterError`: the rows of every finished task are already written, and running the same
command again resumes with the missing episodes. An error raised by the episode code itself
is re-raised as it is (a bad input: its `InputError`; a bug: its traceback).
"""

from __future__ import annotations

import os
import socket
from collections.abc import Iterator
from typing import Any

from vistrack.baselines.tournament.workers import Done, Task, run_task
from vistrack.envs.errors import InputError

TASK_RETRIES = 3
"""Times Ray runs a task again after losing its node or worker (Ray's own default for tasks)."""


class ClusterError(RuntimeError):
    """Ray lost work it could not recover (a node or worker died and the retries are spent)."""


def _ray() -> Any:
    try:
        import ray
    except ImportError:
        raise InputError("the ray backend needs Ray: pip install 'vistrack[ray]'") from None
    return ray


RAY_CLIENT_PORT = 10001
"""Ray Client's default port (``ray://HOST`` without a port)."""


def check_reachable(address: str, timeout: float = 5.0) -> None:
    """Refuse a cluster address that nothing answers on (Ray itself retries for minutes).

    ``HOST:PORT`` (a head node's GCS) and ``ray://HOST[:PORT]`` (Ray Client, port 10001 by
    default) are checked with one TCP connection; other forms (``auto``, ``local``) are left to Ray.

    Raises:
        InputError: an empty host, a bad port, or no TCP connection within `timeout` seconds.
    """
    target, client = address.strip(), False
    if target.lower().startswith("ray://"):
        target, client = target[len("ray://"):].rstrip("/"), True
        if not target:
            raise InputError(f"RAY_ADDRESS {address!r}: no host after ray:// (ray://HOST[:PORT])")
        if not target.rpartition("]")[2].count(":"):
            target = f"{target}:{RAY_CLIENT_PORT}"
    host, sep, port = target.rpartition(":")
    if not sep or not host or "/" in target:
        return
    if not port.isdigit() or not 0 < int(port) < 65536:
        if client:
            raise InputError(f"RAY_ADDRESS {address!r}: the port must be a number in 1..65535")
        return
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=timeout).close()
    except OSError as exc:
        what = "no Ray Client server (ray start --head, port 10001) answers there" if client else \
            "no Ray cluster answers there"
        raise InputError(f"RAY_ADDRESS {address!r}: {what} ({exc.strerror or exc}); "
                         f"start one with `ray start --head`, or unset RAY_ADDRESS for a local instance") from None


def execute_ray(tasks: list[Task], *, address: str | None = None,
                num_cpus: int | None = None) -> Iterator[Done]:
    """Rows (and CPU s) of each task as it finishes on the Ray cluster (started locally if none is named).

    Args:
        tasks: tasks from `runner.plan`.
        address: cluster address (default: RAY_ADDRESS, else a new local instance; an instance
            this process is already connected to is used as it is).
        num_cpus: CPUs of a new local instance (default: all).

    Raises:
        ClusterError: Ray lost a task for good (see the module docstring).
        InputError: the address is a HOST:PORT or ray:// address that nothing answers on; an
            episode's bad input.
    """
    ray = _ray()
    started = False
    if not ray.is_initialized():
        address = address or os.environ.get("RAY_ADDRESS")
        if address:
            check_reachable(address)
        kwargs: dict[str, Any] = {"address": address} if address else {"address": "local", "num_cpus": num_cpus}
        ray.init(include_dashboard=False, log_to_driver=False,
                 runtime_env={"env_vars": {"OMP_NUM_THREADS": "1", "SDL_VIDEODRIVER": "dummy"}}, **kwargs)
        started = True
    remote = ray.remote(num_cpus=1, max_retries=TASK_RETRIES)(run_task)
    pending = [remote.remote(t) for t in tasks]
    try:
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            try:
                result = ray.get(done[0])
            except ray.exceptions.RayTaskError as exc:  # the episode code raised: its own error
                cause = exc.cause
                raise (cause if isinstance(cause, BaseException) else exc) from None
            except ray.exceptions.RayError as exc:  # the cluster lost the task
                first = (str(exc).strip().splitlines() or [""])[0]
                raise ClusterError(f"Ray lost a task of the tournament ({type(exc).__name__}: {first})") from exc
            yield result
    finally:
        for ref in pending:
            ray.cancel(ref, force=True)
        if started:
            ray.shutdown()
