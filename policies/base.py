"""The one policy interface shared by analytic, scripted and learned policies.

A policy maps one agent's observation to that agent's action, a velocity command in
[-1, 1]^2 (the env scales it by the agent's max speed and clips it to the unit disc).
Every policy receives the exact `WorldState` too; unprivileged policies (learned ones,
`random`) ignore it, privileged ones (the corner pursuer, pursuit fields, scripted
evaders) read the map and both positions from it, never from env internals.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from vistrack.envs.state import WorldState


@runtime_checkable
class Policy(Protocol):
    """One agent's observation (and the world snapshot) -> that agent's action."""

    agent: str
    """Agent id this policy controls, e.g. "pursuer_0" or "evader_0"."""

    def reset(self, seed: int | None = None) -> None:
        """Start a new episode; seed any randomness of the policy."""
        ...

    def act(self, obs: np.ndarray, state: WorldState) -> np.ndarray:
        """Return a (2,) float32 action in [-1, 1]^2."""
        ...


def heading_to_action(heading: np.ndarray, speed_fraction: float = 1.0) -> np.ndarray:
    """A unit heading (or zero) -> an action that the env turns into that velocity.

    The env clips actions to the unit disc, so a unit vector commands full speed.
    """
    h = np.asarray(heading, dtype=np.float64)
    n = float(np.hypot(h[0], h[1]))
    if not np.isfinite(n) or n == 0.0:
        return np.zeros(2, dtype=np.float32)
    return (h / n * speed_fraction).astype(np.float32)


@dataclass(frozen=True)
class PolicyEntry:
    """A policy in the registry: its name, role, factory ``factory(agent, **kwargs) -> Policy``,
    one-line description and kind ("analytic", "scripted" or "learned")."""

    name: str
    role: str
    factory: Callable[..., Any]
    description: str
    kind: str = "scripted"
