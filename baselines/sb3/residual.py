"""Residual learned policies: a base policy's action plus a learned, bounded correction.

A model trained with ``TrainConfig.residual = BASE`` (``vistrack train --residual field-time``)
does not output the action it plays: its output, clipped to [-1, 1]^2 and put into the unit disc
as every learned action is (`vistrack.baselines.sb3.wrappers.gain_action`, with the model's action
gain), is a correction ``c``, and the action played is

    a = disc(base(obs, state) + scale * c)

where ``base`` is the registered policy `BASE` of the learner's role (e.g. the analytic
`field-time` pursuer) acting in the same world at every env step, ``scale`` the correction's bound
(``TrainConfig.residual_scale``) and ``disc`` the projection back into the unit disc (actions are
velocities of at most full speed). With action repeat k the correction is decided every k steps
and held in between; the base acts at every step, as it would on its own.

The model stays one learned policy: its sidecar records ``residual`` (``{"base": BASE, "scale":
s}``), `vistrack.baselines.sb3.adapters.load_policy` rebuilds the base from it, and the model path
or registered name plays wherever any policy does (tournament, stress test, `play`, batched
opponents). It is not unprivileged, though: it sees the world state through its base (as the base
does on its own). A freshly initialised PPO actor outputs a mean correction of ~0 (SB3 initialises
the action layer with gain 0.01), so the deterministic residual policy starts as its base exactly
up to that small offset, and learning can only move it by at most `scale` per axis.

Frame and conventions: actions are world-frame velocity commands in units of the agent's
speed, float32; ``disc`` maps v to v / |v| where |v| > 1.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from vistrack.envs.errors import InputError

DEFAULT_SCALE = 0.5
"""The default bound of the learned correction per axis (in units of full speed)."""


def combine(base: np.ndarray, correction: np.ndarray, scale: float) -> np.ndarray:
    """(B, 2) or (2,) float32 actions: ``disc(base + scale * clip(correction, -1, 1))``.

    Row by row the same float operations for any B (the scalar and the batched residual policy
    give equal actions bit for bit).
    """
    from vistrack.baselines.sb3.wrappers import into_unit_disc

    b = np.asarray(base, dtype=np.float64)
    c = np.clip(np.asarray(correction, dtype=np.float64), -1.0, 1.0)
    return into_unit_disc(b + float(scale) * c).astype(np.float32)


def residual_of(meta: Mapping[str, Any] | None) -> tuple[str, float] | None:
    """(base name, scale) from a sidecar's ``residual`` entry; None for a plain model.

    Raises:
        InputError: a ``residual`` entry that is not ``{"base": str, "scale": number > 0}``.
    """
    entry = None if meta is None else meta.get("residual")
    if entry is None:
        return None
    if not (isinstance(entry, Mapping) and isinstance(entry.get("base"), str) and entry["base"]
            and isinstance(entry.get("scale"), int | float) and not isinstance(entry.get("scale"), bool)
            and float(entry["scale"]) > 0):
        raise InputError(f"model sidecar: residual must be {{'base': NAME, 'scale': number > 0}}, got {entry!r}")
    return str(entry["base"]), float(entry["scale"])


def check_base(base: str, agent: str) -> None:
    """An `InputError` naming the residual's base unless it is a policy of `agent`'s role that is
    not itself a residual model (a base of a base is refused: one correction per policy)."""
    from vistrack.policies.registry import make

    try:
        policy = make(base, agent)
    except InputError as exc:
        raise InputError(f"residual base {base!r}: {exc}") from exc
    if getattr(policy, "residual", None) is not None:
        raise InputError(f"residual base {base!r} is itself a residual model; give its own base instead")


class BatchResidualBase:
    """The base of a batched learner (`vistrack.baselines.sb3.batch_vec_env.BatchVecEnv`): a
    `make_batch` policy of the learner's agent, combined with the learner's corrections."""

    def __init__(self, base: str, agent: str, scale: float) -> None:
        from vistrack.policies import make_batch

        self.name, self.scale = base, float(scale)
        self.policy = make_batch(base, agent)

    @property
    def vectorised(self) -> bool:
        return bool(getattr(self.policy, "vectorised", True))

    def reset(self, seed: Any = None, mask: np.ndarray | None = None) -> None:
        self.policy.reset(seed, mask=mask)

    def actions(self, obs: np.ndarray, state: Any, correction: np.ndarray) -> np.ndarray:
        """(B, 2) float64 actions of every world: the base's plus the held corrections."""
        return combine(self.policy.act(obs, state), correction, self.scale).astype(np.float64)
