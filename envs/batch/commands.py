"""Batched actions -> velocity commands: `TrackingEnv`'s checks and clipping, row by row, bit for bit.

An action is clipped to the unit disc and scaled by the agent's max speed (m/s); a huge finite
action is scaled down first so that its norm cannot overflow; NaN/inf or a wrong shape raises a
ValueError naming the agent and the world. Rows of agents that do not act (frozen worlds,
evaders that have left) are neither checked nor moved: their command is 0.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np


def commands(actions: Mapping[str, Any], agents: list[str], max_speeds: np.ndarray, active: np.ndarray,
             live: np.ndarray | None = None) -> np.ndarray:
    """(B, A, 2) velocity commands in m/s: `TrackingEnv`'s clipping, row by row, bit for bit;
    `live` (B, A): the agents that act (default: every agent of the `active` worlds)."""
    b = len(active)
    if not isinstance(actions, Mapping):
        raise ValueError(f"actions must be a dict agent -> (B, 2) array, got {type(actions).__name__}")
    extra = sorted(set(actions) - set(agents))
    if extra:
        raise ValueError(f"actions for unknown agents {extra}; agents: {agents}")
    cmd = np.empty((b, len(agents), 2))
    for k, a in enumerate(agents):
        act = active if live is None else live[:, k]
        if a not in actions:
            raise ValueError(f"no action for {a}; step() needs one for each of {agents}")
        try:
            x = np.asarray(actions[a], dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"actions[{a!r}] must be a ({b}, 2) array of numbers") from None
        if x.shape == (2,):
            x = np.broadcast_to(x, (b, 2))
        if x.shape != (b, 2):
            raise ValueError(f"actions[{a!r}] must have shape ({b}, 2), got {x.shape}")
        bad = np.flatnonzero(~np.isfinite(x).all(axis=1) & act)
        if len(bad):
            raise ValueError(f"action for {a} in world {bad[0]} is not finite: {x[bad[0]].tolist()}")
        ax, ay = np.where(act, x[:, 0], 0.0), np.where(act, x[:, 1], 0.0)
        with np.errstate(over="ignore"):
            s = ax * ax + ay * ay
        huge = np.isinf(s)
        if huge.any():  # finite but huge: scaled down first, as the scalar env does
            m = np.maximum(np.abs(ax[huge]), np.abs(ay[huge]))
            ax[huge], ay[huge] = ax[huge] / m, ay[huge] / m
            s[huge] = ax[huge] * ax[huge] + ay[huge] * ay[huge]
        norm = np.sqrt(s)
        scale = max_speeds[k] / np.where(norm > 1.0, norm, 1.0)
        cmd[:, k, 0], cmd[:, k, 1] = ax * scale, ay * scale
    return cmd
