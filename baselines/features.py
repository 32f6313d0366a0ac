"""A fixed per-entry rescaling of the observation in front of SB3's MLP (`ScaledObs`).

The env normalises relative positions, the range scan and corner offsets by the map size L
(vistrack.envs.tracking's observation table), so on a 20 m map an opponent 2 m away is an
input of 0.1. A tanh MLP then needs large weights before its action depends on where the
opponent is, and PPO with Adam takes a long time to grow them: a pursuer learns a constant
drift instead of a chase. `observation_scale` multiplies those entries by `RELATIVE_SCALE`
(distances in units of L / 5) and leaves the others (already of order 1) alone. The scale is
part of the saved policy (its features extractor), so a loaded model applies it by itself.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import torch
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor

RELATIVE_SCALE = 5.0
RELATIVE_FIELDS = ("range_scan", "corners")  # plus the first 2 entries (position) of each "other_k"


class ScaledObs(BaseFeaturesExtractor):
    """Features = observation * scale (a constant vector, saved with the model)."""

    def __init__(self, observation_space: gym.spaces.Box, scale: Sequence[float]) -> None:
        if len(scale) != observation_space.shape[0]:
            raise ValueError(f"scale has {len(scale)} entries, the observation {observation_space.shape[0]}")
        super().__init__(observation_space, features_dim=observation_space.shape[0])
        self.register_buffer("scale", torch.as_tensor(list(scale), dtype=torch.float32))

    def forward(self, observations: torch.Tensor) -> torch.Tensor:
        return observations * self.scale


def observation_scale(layout: Sequence[Sequence[Any]]) -> list[float]:
    """Per-entry scale for an observation signature's layout ([[field, size], ...])."""
    scale: list[float] = []
    for name, size in layout:
        size = int(size)
        if name in RELATIVE_FIELDS:
            scale += [RELATIVE_SCALE] * size
        elif str(name).startswith("other_"):
            scale += [RELATIVE_SCALE] * 2 + [1.0] * (size - 2)
        else:
            scale += [1.0] * size
    return scale
