"""Shared fixtures: a small env factory and the seeds most tests run."""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any

import pytest

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("MPLBACKEND", "Agg")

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
