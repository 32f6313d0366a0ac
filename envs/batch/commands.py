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

from vistrack.envs.batch.kernel import kernel


@kernel
def clip_into(x, act, speed, cmd, k):  # pragma: no cover - compiled
    """cmd[w, k] = the scalar env's command of action x[w] (B, 2) at max speed `speed` for the rows
    where act[w], 0 elsewhere; returns the first acting row whose action is not finite (-1: none).
    Per row the scalar env's float64 operations in its order (a huge finite action scaled down by
    its largest component first)."""
    for w in range(len(x)):
        if not act[w]:
            cmd[w, k, 0], cmd[w, k, 1] = 0.0, 0.0
            continue
        ax, ay = np.float64(x[w, 0]), np.float64(x[w, 1])
        if not (np.isfinite(ax) and np.isfinite(ay)):
            return w
        s = ax * ax + ay * ay
        if np.isinf(s):
            m = max(abs(ax), abs(ay))
            ax, ay = ax / m, ay / m
            s = ax * ax + ay * ay
        norm = np.sqrt(s)
        scale = speed / (norm if norm > 1.0 else 1.0)
        cmd[w, k, 0], cmd[w, k, 1] = ax * scale, ay * scale
    return -1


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
            x = np.asarray(actions[a])
            if x.dtype != np.float32 and x.dtype != np.float64:
                x = x.astype(np.float64)
        except OverflowError:  # Python ints beyond float64
            raise ValueError(f"actions[{a!r}] holds a number too large for a float64") from None
        except (TypeError, ValueError):
            raise ValueError(f"actions[{a!r}] must be a ({b}, 2) array of numbers") from None
        if x.shape == (2,):
            x = np.broadcast_to(x, (b, 2))
        if x.shape != (b, 2):
            raise ValueError(f"actions[{a!r}] must have shape ({b}, 2), got {x.shape}")
        bad = clip_into(x, act, float(max_speeds[k]), cmd, k)
        if bad >= 0:
            raise ValueError(f"action for {a} in world {bad} is not finite: {x[bad].astype(np.float64).tolist()}")
    return cmd
