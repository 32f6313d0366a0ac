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

With ``sightline`` ((index of the opponent's relative position, index of the corner block,
number of corners); `sightline_indices`), the features also describe where the sight line
lies relative to each of the K nearest convex obstacle vertices the observation lists. With
r = opponent - self and c = vertex - self (both /L, as observed), per vertex:

* ``perp = cross(r / |r|, c)``: the vertex's signed distance from the line through both
  players (its sign says on which side of the sight line the vertex lies);
* ``along = (r . c) / |r|^2``: where the vertex's foot falls along the sight line (0 at self,
  1 at the opponent; a vertex with 0 < along < 1 and perp near 0 is about to cut the line);
* ``gap``: the distance from the vertex to the sight segment (the clearance that
  `OcclusionShaping` rewards an evader for shrinking; LOS breaks when it reaches 0 while the
  vertex sweeps across);
* ``c / |c|``: the unit vector toward the vertex (a run to it at full speed).

Distances are scaled by `RELATIVE_SCALE` as the other relative entries, ``along`` is clipped to
[-4, 4]. `TrainConfig.obs_sightline` turns them on; docs/learning.md shows the learning curves
with and without. Everything is computed from the observation
itself inside the network, so the saved model (and its batched form) needs nothing else.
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
                 directions: Sequence[int] = (), sightline: Sequence[int] | None = None) -> None:
        n = observation_space.shape[0]
        if len(scale) != n:
            raise ValueError(f"scale has {len(scale)} entries, the observation {n}")
        bad = [i for i in directions if not 0 <= int(i) <= n - 2]
        if bad:
            raise ValueError(f"directions {bad} are not 2-vectors of a {n}-entry observation")
        line = _check_sightline(sightline, n)
        extra = 2 * len(directions) + (SIGHTLINE_PER_CORNER * line[2] if line else 0)
        super().__init__(observation_space, features_dim=n + extra)
        self.register_buffer("scale", torch.as_tensor(list(scale), dtype=torch.float32))
        self.directions = [int(i) for i in directions]
        self.sightline = line

    def forward(self, observations: torch.Tensor) -> torch.Tensor:
        features = [observations * self.get_buffer("scale")]
        for i in self.directions:
            rel = observations[..., i:i + 2]
            norm = torch.linalg.vector_norm(rel, dim=-1, keepdim=True)
            features.append(rel / norm.clamp_min(1e-6))
        if self.sightline is not None:
            features.append(sightline_features(observations, *self.sightline))
        return torch.cat(features, dim=-1) if len(features) > 1 else features[0]


SIGHTLINE_PER_CORNER = 5
"""Sight-line features per listed vertex: perp, along, gap, and the unit vector to it (2)."""


def sightline_features(obs: torch.Tensor, other: int, corners: int, k: int) -> torch.Tensor:
    """(..., 5 k) features of the sight line self -> opponent against each listed vertex (module docstring)."""
    r = obs[..., other:other + 2].unsqueeze(-2)                              # (..., 1, 2)
    c = obs[..., corners:corners + 2 * k].reshape(*obs.shape[:-1], k, 2)    # (..., k, 2)
    rr = (r * r).sum(-1, keepdim=True).clamp_min(1e-12)                      # (..., 1, 1)
    u = r / rr.sqrt()
    perp = u[..., 0:1] * c[..., 1:2] - u[..., 1:2] * c[..., 0:1]
    t = (r * c).sum(-1, keepdim=True) / rr
    gap = torch.linalg.vector_norm(c - t.clamp(0.0, 1.0) * r, dim=-1, keepdim=True)
    to_c = c / torch.linalg.vector_norm(c, dim=-1, keepdim=True).clamp_min(1e-6)
    out = torch.cat([RELATIVE_SCALE * perp, t.clamp(-4.0, 4.0), RELATIVE_SCALE * gap, to_c], dim=-1)
    return out.reshape(*obs.shape[:-1], SIGHTLINE_PER_CORNER * k)


def _check_sightline(sightline: Sequence[int] | None, n: int) -> tuple[int, int, int] | None:
    if sightline is None:
        return None
    if len(sightline) != 3:
        raise ValueError(f"sightline must be (opponent index, corners index, number of corners), got {sightline!r}")
    other, corners, k = (int(v) for v in sightline)
    if not (0 <= other <= n - 2 and k >= 1 and 0 <= corners and corners + 2 * k <= n):
        raise ValueError(f"sightline {sightline!r} does not fit a {n}-entry observation")
    return other, corners, k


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


def sightline_indices(layout: Sequence[Sequence[Any]]) -> list[int] | None:
    """(index of "other_0", index of "corners", number of corners) of a layout, or None without both."""
    starts, i = {}, 0
    for name, size in layout:
        starts[str(name)] = (i, int(size))
        i += int(size)
    if "other_0" not in starts or "corners" not in starts or starts["corners"][1] < 2:
        return None
    return [starts["other_0"][0], starts["corners"][0], starts["corners"][1] // 2]
