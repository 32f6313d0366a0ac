"""The Ray backend as it is used: a 2-node cluster, a worker node killed mid-tournament, a resume.

The cluster is simulated on this machine (`ray.cluster_utils.Cluster`: a head node with no CPU
and a worker node of one CPU, separate raylets). The driver reaches it the documented way,
through RAY_ADDRESS. After the first result arrives, the worker node is killed (SIGKILL) while
it runs its next task (seen in /proc: Linux), and a fresh node joins. That must lose and duplicate nothing:
with Ray's retries the run completes; with retries off it stops with `ClusterError`, keeps
every finished row, and running it again plays exactly the missing episodes. Either way the
rows are the local pool's, row for row. Ray is part of the `test` extra.
"""

from __future__ import annotations

import contextlib
import io
import os
import re
import socket
import time
from pathlib import Path

import pytest
import ray
from ray.cluster_utils import Cluster

from vistrack.baselines.cli import main
from vistrack.baselines.tournament import ray_backend, runner
from vistrack.baselines.tournament import tournament_config as tconfig
from vistrack.baselines.tournament.runner import run_tournament
from vistrack.baselines.tournament.store import RESULTS, read_rows

RAW = {
    "episodes": 3, "dt": 0.1, "max_cycles": 600, "workers": 2, "gifs": 0,
    "policies": {"pursuers": ["corner", "greedy"], "evaders": ["random", "tangent"]},
    "maps": [{"name": "corner", "wedge_deg": 90}, "office"],
}
needs_proc = pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="watches the node's workers in /proc")
TOTAL = 2 * 2 * 2 * 3  # 8 tasks of 3 seeds (each with a 600-step episode: 0.2 s or more of work)


def key(r):
    return (r["pursuer"], r["evader"], r["map"], r["seed"])


def by_key(rows):
    keys = [key(r) for r in rows]
    assert len(keys) == len(set(keys)), "an episode written twice"
    return {key(r): r for r in rows}


@pytest.fixture(scope="module")
def local(tmp_path_factory):
    """The reference: the same tournament on the local pool (in-process, one worker)."""
    cfg = tconfig.from_dict(RAW)
    out = tmp_path_factory.mktemp("local")
    run_tournament(cfg, out, workers=1, progress=False)
    return cfg, by_key(read_rows(out / RESULTS))


@pytest.fixture(scope="module")
def head():
    """A head node with no CPU: every task runs on the worker nodes the tests add (own raylets)."""
    c = Cluster(initialize_head=True, head_node_args={"num_cpus": 0, "include_dashboard": False})
    yield c
    if ray.is_initialized():
        ray.shutdown()
    c.shutdown()


@pytest.fixture
def cluster(head, monkeypatch):
    """The head and one worker node of 1 CPU, named through RAY_ADDRESS (the way a real cluster is)."""
    monkeypatch.setenv("RAY_ADDRESS", head.address)
    head.add_node(num_cpus=1)
    head.wait_for_nodes()
    yield head
    for node in list(head.worker_nodes):
        head.remove_node(node, allow_graceful=False)


def runs_a_task(node) -> bool:
    """Whether a worker process of `node` is inside `run_task` (Ray titles it ``ray::run_task``)."""
    raylet = node.all_processes["raylet"][0].process.pid
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            ppid = int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[1])
            title = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")[0]
        except (OSError, IndexError, ValueError):
            continue  # the process ended meanwhile
        if ppid == raylet and title == b"ray::run_task":
            return True
    return False


def kill_after_first_result(cluster):
    """An `on_row` that, at the first row, kills the only worker node mid-task and starts a fresh one.

    It waits until the node runs a task (its next one, queued behind the first), then kills it
    (SIGKILL: raylet, workers, object store) within milliseconds, well inside that task. The
    fresh node lets the tasks still queued (and any retry) run.
    """
    seen = []

    def on_row(row):
        seen.append(row)
        if len(seen) == 1:
            (node,) = cluster.worker_nodes
            deadline = time.monotonic() + 60
            while not runs_a_task(node):
                assert time.monotonic() < deadline, "the worker node never ran a second task"
                time.sleep(0.005)
            cluster.remove_node(node, allow_graceful=False)
            cluster.add_node(num_cpus=1)
            cluster.wait_for_nodes()
    return on_row


@needs_proc
def test_worker_node_killed_mid_tournament_loses_and_duplicates_nothing(local, cluster, tmp_path):
    cfg, ref = local
    summary = run_tournament(cfg, tmp_path, backend="ray", progress=False, on_row=kill_after_first_result(cluster))
    assert summary.played == TOTAL  # Ray ran the killed node's task again on the fresh node
    assert by_key(read_rows(tmp_path / RESULTS)) == ref
    assert not ray.is_initialized()  # execute_ray connected through RAY_ADDRESS and disconnected


@needs_proc
def test_lost_tasks_stop_the_run_and_a_resume_finishes_it(local, cluster, tmp_path, monkeypatch):
    """The same kill with Ray's retries off (as if spent): the task on the killed node is lost."""
    cfg, ref = local
    monkeypatch.setattr(ray_backend, "TASK_RETRIES", 0)
    for attempt in range(3):
        # the scalar path (same rows); still, a task can end between the check that the node runs it
        # and the kill, milliseconds later: then no task is lost and the run must simply be whole
        out = tmp_path / f"attempt{attempt}"
        try:
            summary = run_tournament(cfg, out, backend="ray", progress=False, batch=False,
                                     on_row=kill_after_first_result(cluster))
        except ray_backend.ClusterError as exc:
            assert re.search(r"Ray lost a task of the tournament \(", str(exc)), exc
            break
        assert summary.played == TOTAL and by_key(read_rows(out / RESULTS)) == ref
    else:
        pytest.fail("three kills in a row landed between tasks: no lost task to test")
    assert not ray.is_initialized()
    saved = by_key(read_rows(out / RESULTS))
    assert 0 < len(saved) < TOTAL and all(saved[k] == ref[k] for k in saved)
    monkeypatch.setattr(ray_backend, "TASK_RETRIES", 3)
    summary = run_tournament(cfg, out, backend="ray", progress=False)  # the same command resumes
    assert (summary.resumed, summary.played) == (len(saved), TOTAL - len(saved))
    assert by_key(read_rows(out / RESULTS)) == ref


def test_a_local_ray_instance_matches_the_local_pool(local, tmp_path, monkeypatch):
    """Without RAY_ADDRESS, execute_ray starts (and stops) a local instance of its own."""
    cfg, ref = local
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    summary = run_tournament(cfg, tmp_path, backend="ray", progress=False)
    assert summary.played == TOTAL and by_key(read_rows(tmp_path / RESULTS)) == ref
    assert not ray.is_initialized()


TINY = ('episodes = 1\nworkers = 1\ngifs = 0\ndt = 0.1\nmax_cycles = 5\n'
        '[policies]\npursuers = ["greedy"]\nevaders = ["random"]\n[[maps]]\nname = "office"\n')


def cli(argv):
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = main(argv)
    return code, [line for line in err.getvalue().splitlines() if line.strip()]


def test_a_ray_address_nothing_answers_on_is_one_line(tmp_path, monkeypatch):
    """Ray itself retries such an address for minutes; vistrack refuses it at once."""
    (tmp_path / "t.toml").write_text(TINY)
    with socket.socket() as s:  # a port that was free a moment ago: nothing listens there
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    monkeypatch.setenv("RAY_ADDRESS", f"127.0.0.1:{port}")
    code, lines = cli(["tournament", str(tmp_path / "t.toml"), "--backend", "ray", "--out", str(tmp_path / "o"),
                       "--no-progress"])
    assert code == 2 and lines[-1].startswith(f"vistrack tournament: error: RAY_ADDRESS '127.0.0.1:{port}': "
                                              "no Ray cluster answers there")
    assert not ray.is_initialized() and not (tmp_path / "o" / RESULTS).exists()


def test_a_ray_client_address_nothing_answers_on_fails_fast(tmp_path, monkeypatch):
    """ray://HOST[:PORT] (Ray Client) is checked too: one line within the connect timeout, not Ray's retries."""
    from vistrack.baselines.tournament.ray_backend import check_reachable
    from vistrack.envs.errors import InputError

    (tmp_path / "t.toml").write_text(TINY)
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    monkeypatch.setenv("RAY_ADDRESS", f"ray://127.0.0.1:{port}")
    t0 = time.perf_counter()
    code, lines = cli(["tournament", str(tmp_path / "t.toml"), "--backend", "ray", "--out", str(tmp_path / "o"),
                       "--no-progress"])
    assert time.perf_counter() - t0 < 60  # Ray Client alone retries for minutes
    assert code == 2 and lines[-1].startswith(f"vistrack tournament: error: RAY_ADDRESS 'ray://127.0.0.1:{port}': "
                                              "no Ray Client server")
    assert not ray.is_initialized() and not (tmp_path / "o" / RESULTS).exists()
    for bad, says in (("ray://", "no host after ray://"), ("ray://h:99999", "port must be a number")):
        with pytest.raises(InputError, match=says):
            check_reachable(bad)
    with socket.socket() as server:  # something listens: accepted (Ray decides the rest)
        server.bind(("127.0.0.1", 0))
        server.listen()
        check_reachable(f"ray://127.0.0.1:{server.getsockname()[1]}/")
        check_reachable(f"127.0.0.1:{server.getsockname()[1]}")
    check_reachable("auto")


def test_a_lost_task_in_the_cli_is_one_line_that_says_how_to_resume(tmp_path, monkeypatch):
    (tmp_path / "t.toml").write_text(TINY)
    out = tmp_path / "o"

    def lose(cfg, out, **kwargs):  # what run_tournament raises when Ray gives up, after one row
        run_tournament(cfg, out, progress=False)
        raise ray_backend.ClusterError("Ray lost a task of the tournament (NodeDiedError: node gone)")

    monkeypatch.setattr(runner, "run_tournament", lose)
    code, lines = cli(["tournament", str(tmp_path / "t.toml"), "--backend", "ray", "--out", str(out), "--no-progress"])
    assert code == 1 and "Traceback" not in "\n".join(lines)
    assert lines[-1] == (f"vistrack tournament: error: Ray lost a task of the tournament (NodeDiedError: node gone); "
                         f"1 episode is saved in {out / RESULTS}; run the same command to resume")
