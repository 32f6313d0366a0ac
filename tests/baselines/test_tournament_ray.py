"""The optional Ray backend writes the same rows as the local pool (needs the 'ray' extra).

Skipped when Ray is not installed (the default install has no Ray). With Ray installed it
starts a local two-CPU Ray instance (about 10 s on 2 cores) and runs a tiny tournament.
"""

from __future__ import annotations

import pytest

from vistrack.baselines.tournament import tournament_config as tconfig
from vistrack.baselines.tournament.runner import run_tournament
from vistrack.baselines.tournament.store import RESULTS, read_rows

ray = pytest.importorskip("ray", reason="the Ray backend needs the 'ray' extra (pip install -e '.[ray]')")

RAW = {
    "episodes": 2, "dt": 0.1, "max_cycles": 30, "workers": 1, "gifs": 0,
    "policies": {"pursuers": ["corner", "greedy"], "evaders": ["random"]},
    "maps": [{"name": "corner", "wedge_deg": 90}, "office"],
}


def key(r):
    return (r["pursuer"], r["evader"], r["map"], r["seed"])


def test_ray_backend_matches_local(tmp_path, monkeypatch):
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    cfg = tconfig.from_dict(RAW)
    run_tournament(cfg, tmp_path / "local", progress=False)
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        summary = run_tournament(cfg, tmp_path / "ray", backend="ray", progress=False)
    finally:
        ray.shutdown()
    assert summary.played == 8
    local = sorted(read_rows(tmp_path / "local" / RESULTS), key=key)
    remote = sorted(read_rows(tmp_path / "ray" / RESULTS), key=key)
    assert remote == local
