"""Packaging and architecture: the public API, py.typed, no bare top-level names, the import contracts."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_public_api():
    import vistrack.envs as envs
    import vistrack.policies as policies

    assert {"TrackingEnv", "EnvConfig", "GameParams", "parallel_env", "env", "raw_env"} <= set(envs.__all__)
    assert envs.raw_env is envs.TrackingEnv
    assert {"Policy", "make", "play", "names"} <= set(policies.__all__)
    assert "greedy" in policies.names("pursuer")


def test_py_typed_and_no_bare_packages():
    import vistrack.baselines
    import vistrack.envs
    import vistrack.policies

    for pkg in (vistrack.envs, vistrack.policies, vistrack.baselines):
        assert (Path(pkg.__file__).parent / "py.typed").is_file()
    assert not {"envs", "policies", "baselines"} & set(sys.modules)


def test_import_contracts_hold():
    """The layers envs <- policies <- baselines, no cycles, matplotlib and torch where they belong
    (the contracts in pyproject.toml, also run by `make lint`)."""
    exe = shutil.which("lint-imports") or str(Path(sys.executable).with_name("lint-imports"))
    if not Path(exe).exists():
        pytest.skip("import-linter is not installed (pip install 'vistrack[lint]')")
    out = subprocess.run([exe, "--no-cache"], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout[-3000:]
