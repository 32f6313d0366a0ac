"""A learned policy (`SB3Policy`) in B worlds at once: one forward pass of its network per step.

`SB3Policy.batch_form()` returns a `SB3BatchPolicy` (this is what `vistrack.policies.make_batch`
gives for a learned name or a ``*.zip`` path). Per world it keeps what the scalar policy keeps:
the action held for `action_repeat` steps and the step count; the worlds that decide this step
are predicted together. Where the model's actor is supported by
`vistrack.baselines.sb3.exact_forward` (PPO/A2C MLPs: every shipped model), the scalar and the
batched policy both act through its batch-size-independent kernel, so the actions are equal bit
for bit (``matches_scalar``); otherwise through `model.predict`, equal up to float32 roundoff of
the batched matrix products (``matches_scalar = False``). Recurrent models (sb3-contrib's RecurrentPPO) would need a hidden state per world: they
run in the scalar-loop fallback.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from vistrack.policies.batch import BatchPolicyBase, ScalarLoop

if TYPE_CHECKING:
    from vistrack.envs.batch.snapshot import BatchWorldState

SB3Policy = Any  # `vistrack.baselines.sb3.adapters.SB3Policy` (not imported: adapters imports this module)


class SB3BatchPolicy(BatchPolicyBase):
    """`SB3Policy` for every world (see the module docstring)."""

    def __init__(self, proto: SB3Policy) -> None:
        super().__init__(proto.agent, proto.name)
        self._proto = proto
        # Bit-equal to the scalar policy where both act through the same exact kernel.
        self.matches_scalar = proto.exact_actor() is not None
        self._held = np.zeros((0, 2), dtype=np.float32)
        self._count = np.zeros(0, dtype=np.int64)
        # a residual model (`vistrack.baselines.sb3.residual`): its base's batched form acts too
        self._base: Any = None
        self._base_now = np.zeros((0, 2), dtype=np.float32)
        if getattr(proto, "residual", None) is not None:
            from vistrack.policies import make_batch

            self._base = make_batch(proto.residual[0], proto.agent)
            self.vectorised = bool(getattr(self._base, "vectorised", True))
            self.matches_scalar = self.matches_scalar and bool(getattr(self._base, "matches_scalar", True))

    def reset(self, seed: Any = None, mask: np.ndarray | None = None) -> None:
        super().reset(seed, mask)
        if self._base is not None:
            self._base.reset(seed, mask=mask)

    def act(self, obs: np.ndarray | None, state: BatchWorldState) -> np.ndarray:
        if self._base is not None:  # the base acts in the same worlds, before the corrections
            self._base_now = np.asarray(self._base.act(obs, state), dtype=np.float32)
        return super().act(obs, state)

    def _start(self, rows: np.ndarray, seeds: list[int], state: BatchWorldState) -> None:
        b = state.num_envs
        if len(self._count) != b:
            self._held = np.zeros((b, 2), dtype=np.float32)
            self._count = np.zeros(b, dtype=np.int64)
        self._count[rows] = 0

    def _act(self, obs: np.ndarray | None, state: BatchWorldState, rows: np.ndarray) -> np.ndarray:
        p = self._proto
        if obs is None:
            raise ValueError(f"{p.name} is a learned policy: it needs the observations (obs is None)")
        x = np.asarray(obs, dtype=np.float32)[rows]
        expected = tuple(p.model.observation_space.shape)
        if x.shape[1:] != expected:
            p.act(x[0])  # the scalar policy's own error message (names the layouts)
        decide = rows[self._count[rows] % p.action_repeat == 0]
        if len(decide):
            x = np.asarray(obs, dtype=np.float32)[decide]
            exact = p.exact_actor()
            if exact is not None:
                action = exact(x)
            else:
                action, _ = p.model.predict(x, state=None, episode_start=np.ones(len(decide), dtype=bool),
                                            deterministic=p.deterministic)
            a = np.clip(np.asarray(action, dtype=np.float32).reshape(-1, 2), -1.0, 1.0)
            self._held[decide] = _gain(a, p.action_gain)
        self._count[rows] += 1
        if self._base is not None:
            from vistrack.baselines.sb3.residual import combine

            return combine(self._base_now[rows], self._held[rows], self._proto.residual[1])
        return self._held[rows]


def _gain(action: np.ndarray, gain: float) -> np.ndarray:
    """`vistrack.baselines.sb3.wrappers.gain_action` row by row, with the same float operations."""
    from vistrack.baselines.sb3.wrappers import into_unit_disc

    return into_unit_disc(float(gain) * action.astype(np.float64)).astype(np.float32)


def batch_form(proto: SB3Policy) -> Any:
    """The batched form of a fresh `SB3Policy`: one forward pass, or the loop for recurrent models."""
    if getattr(proto.model.policy, "lstm_actor", None) is not None:
        return ScalarLoop(proto, proto.name)
    return SB3BatchPolicy(proto)
