"""A fixed per-entry rescaling of the observation in front of SB3's MLP (`ScaledObs`).

The env normalises relative positions, the range scan and corner offsets by the map size L
(vistrack.envs.tracking's observation table), so on a 20 m map an opponent 2 m away is an
input of 0.1. A tanh MLP then needs large weights before its action depends on where the
opponent is, and PPO with Adam takes a long time to grow them: a pursuer learns a constant
drift instead of a chase. `observation_scale` multiplies those entries by `RELATIVE_SCALE`
(distances in units of L / 5) and leaves the others (already of order 1) alone. The scale is
part of the saved policy (its features extractor), so a loaded model applies it by itself.

With ``directions`` (the observation indices where each opponent's relative position
starts; `direction_indices`), the features also get the unit vector toward each opponent.
A chase is "run along rel / |rel|": an MLP fed rel alone slows down as the opponent comes
near (its output is about linear in small inputs), while greedy pursuit keeps full speed.
Pursuers train with it by default (`TrainConfig.obs_directions`).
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
    """Features = observation * scale (a constant vector, saved with the model), then for each
    index i in `directions` the unit vector of observation[i : i + 2] (zero for a zero vector)."""

    def __init__(self, observation_space: gym.spaces.Box, scale: Sequence[float],
                 directions: Sequence[int] = ()) -> None:
        n = observation_space.shape[0]
        if len(scale) != n:
            raise ValueError(f"scale has {len(scale)} entries, the observation {n}")
        bad = [i for i in directions if not 0 <= int(i) <= n - 2]
        if bad:
            raise ValueError(f"directions {bad} are not 2-vectors of a {n}-entry observation")
        super().__init__(observation_space, features_dim=n + 2 * len(directions))
        self.register_buffer("scale", torch.as_tensor(list(scale), dtype=torch.float32))
        self.directions = [int(i) for i in directions]

    def forward(self, observations: torch.Tensor) -> torch.Tensor:
        features = [observations * self.get_buffer("scale")]
        for i in self.directions:
            rel = observations[..., i:i + 2]
            norm = torch.linalg.vector_norm(rel, dim=-1, keepdim=True)
            features.append(rel / norm.clamp_min(1e-6))
        return torch.cat(features, dim=-1) if self.directions else features[0]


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


def direction_indices(layout: Sequence[Sequence[Any]]) -> list[int]:
    """Where each opponent's relative position ("other_k", first 2 entries) starts."""
    out, i = [], 0
    for name, size in layout:
        if str(name).startswith("other_"):
            out.append(i)
        i += int(size)
    return out
