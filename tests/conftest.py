"""Shared fixtures: a small env factory and the seeds most tests run."""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any

import pytest

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("MPLBACKEND", "Agg")



@pytest.fixture(scope="session", autouse=True)
def _sb3_logs_in_pytest_tmp(tmp_path_factory: pytest.TempPathFactory) -> None:
    """Models a test builds without a log folder (`PPO(...).learn()` in the conformance and client
    tests) log where SB3_LOGDIR says, else SB3 makes a new /tmp/SB3-<time> folder per learn() call:
    here, one folder in pytest's own temporary tree (which pytest prunes)."""
    os.environ.setdefault("SB3_LOGDIR", str(tmp_path_factory.mktemp("sb3-logs")))


SEEDS = (0, 1, 2)
"""The seeds most tests run (through the `seed` fixture; tests never import this module)."""


@pytest.fixture(params=SEEDS, ids=lambda s: f"seed{s}")
def seed(request: pytest.FixtureRequest) -> int:
    """Each of `SEEDS` in turn."""
    return int(request.param)


@pytest.fixture
def make_env() -> Callable[..., Any]:
    """`make_env(**kwargs)` -> a fresh TrackingEnv (pillars map and 8 rays unless overridden)."""
    from vistrack.envs.tracking import TrackingEnv

    def factory(**kwargs: Any) -> TrackingEnv:
        return TrackingEnv(**{"map": "pillars", "n_rays": 8, **kwargs})

    return factory
