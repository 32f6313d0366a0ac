"""A learned policy's deterministic action computed the same way for one row and for B rows.

torch's matrix products sum in an order that depends on the batch size (BLAS blocking), and
its vectorised ``tanh`` differs from the scalar one in the last bit at the tail of a tensor, so
`model.predict` on B observations is not row i's `model.predict` bit for bit (measured: up to
4e-7 in 163 of 300 actions of ``ppo-evader-greedy``), and a batched episode could part from the
scalar one. `ExactActor` evaluates the actor instead with one compiled kernel (numba) that runs
the same instructions for every row, whatever B and the row's place in the batch: features,
then each layer as a float64 sum over its inputs in index order, then the activation. So the
scalar `SB3Policy.act` (B = 1) and its batched form (`SB3BatchPolicy`, B worlds) give the same
actions to the last bit, and batched tournaments and evaluations equal the scalar path
(`tests/baselines/test_exact_forward.py`, `tests/policies/test_play_batch.py`). The result
differs from torch's float32 forward only by roundoff (float64 sums: closer to the exact value;
checked to 1e-5 against `model.predict`).

Supported (else `compile_actor` returns None and the caller keeps `model.predict`): SB3
on-policy actor-critic policies (PPO, A2C) acting deterministically, a `FlattenExtractor` or
`vistrack.baselines.sb3.features.ScaledObs` (directions and sight-line features included) in front, a policy net of Linear layers with Tanh,
ReLU or no activation, a linear Gaussian mean head, no output squashing; actions clipped to the
action space as `predict` does. The weights are re-read whenever torch's version counter of a
parameter moves (an optimiser step in place), so a policy wrapping a model in training follows it.
"""

from __future__ import annotations

from typing import Any

import numba
import numpy as np

RELATIVE_SCALE = 5.0
"""`vistrack.baselines.sb3.features.RELATIVE_SCALE` (not imported: that module imports torch; a test checks they agree)."""

_ACTS = {"Tanh": 1, "ReLU": 2, "Identity": 0}


@numba.njit(cache=True)
def _forward(obs: np.ndarray, scale: np.ndarray, dirs: np.ndarray, line: np.ndarray, w: np.ndarray,
             bias: np.ndarray, shapes: np.ndarray, acts: np.ndarray, low: np.ndarray, high: np.ndarray,
             out: np.ndarray) -> None:  # pragma: no cover - compiled
    n_rows, d = obs.shape
    width = d + 2 * len(dirs) + 5 * line[2]
    for k in range(len(shapes)):
        width = max(width, shapes[k, 0])
    x = np.empty(width)
    y = np.empty(width)
    for r in range(n_rows):
        for j in range(d):
            x[j] = np.float64(obs[r, j]) * scale[j]
        for q in range(len(dirs)):
            i = dirs[q]
            px, py = np.float64(obs[r, i]), np.float64(obs[r, i + 1])
            norm = max(np.sqrt(px * px + py * py), 1e-6)
            x[d + 2 * q] = px / norm
            x[d + 2 * q + 1] = py / norm
        if line[2] > 0:
            _sightline(obs[r], line[0], line[1], line[2], x, d + 2 * len(dirs))
        wo, bo = 0, 0
        for k in range(len(shapes)):
            n_out, n_in = shapes[k, 0], shapes[k, 1]
            for o in range(n_out):
                acc = bias[bo + o]
                for j in range(n_in):
                    acc += w[wo + o * n_in + j] * x[j]
                if acts[k] == 1:
                    acc = np.tanh(acc)
                elif acts[k] == 2:
                    acc = max(acc, 0.0)
                y[o] = acc
            for o in range(n_out):
                x[o] = y[o]
            wo += n_out * n_in
            bo += n_out
        for o in range(out.shape[1]):
            out[r, o] = min(max(np.float32(x[o]), low[o]), high[o])


@numba.njit(cache=True)
def _sightline(o: np.ndarray, other: int, corners: int, k: int, x: np.ndarray,
               at: int) -> None:  # pragma: no cover - compiled
    """`vistrack.baselines.sb3.features.sightline_features` of one row into x[at : at + 5 k] (float64)."""
    rx, ry = np.float64(o[other]), np.float64(o[other + 1])
    rr = max(rx * rx + ry * ry, 1e-12)
    n = np.sqrt(rr)
    ux, uy = rx / n, ry / n
    for m in range(k):
        cx, cy = np.float64(o[corners + 2 * m]), np.float64(o[corners + 2 * m + 1])
        t = (rx * cx + ry * cy) / rr
        tc = min(max(t, 0.0), 1.0)
        gx, gy = cx - tc * rx, cy - tc * ry
        cn = max(np.sqrt(cx * cx + cy * cy), 1e-6)
        x[at + 5 * m] = RELATIVE_SCALE * (ux * cy - uy * cx)
        x[at + 5 * m + 1] = min(max(t, -4.0), 4.0)
        x[at + 5 * m + 2] = RELATIVE_SCALE * np.sqrt(gx * gx + gy * gy)
        x[at + 5 * m + 3] = cx / cn
        x[at + 5 * m + 4] = cy / cn


class ExactActor:
    """The deterministic actor of an SB3 model as a batch-size-independent kernel (module docstring).

    Call with (N, d) float32 observations; returns (N, action_dim) float32 actions.
    """

    def __init__(self, model: Any, features: tuple[np.ndarray, np.ndarray, np.ndarray],
                 layers: list[tuple[Any, int]]) -> None:
        self._model = model
        self._scale, self._dirs, self._line = features
        self._layers = layers
        space = model.action_space
        self._low = np.asarray(space.low, dtype=np.float32)
        self._high = np.asarray(space.high, dtype=np.float32)
        self._versions: tuple[int, ...] | None = None
        self._w = self._b = self._shapes = self._acts = np.zeros(0)

    def _params(self) -> None:
        versions = tuple(p._version for lin, _ in self._layers for p in (lin.weight, lin.bias))
        if versions == self._versions:
            return
        ws, bs = [], []
        for lin, _ in self._layers:
            ws.append(lin.weight.detach().cpu().numpy().astype(np.float64).ravel())
            bs.append(lin.bias.detach().cpu().numpy().astype(np.float64))
        self._w, self._b = np.concatenate(ws), np.concatenate(bs)
        self._shapes = np.array([[lin.out_features, lin.in_features] for lin, _ in self._layers], dtype=np.int64)
        self._acts = np.array([a for _, a in self._layers], dtype=np.int64)
        self._versions = versions

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        x = np.ascontiguousarray(obs, dtype=np.float32).reshape(len(obs), -1)
        self._params()
        out = np.empty((len(x), len(self._low)), dtype=np.float32)
        _forward(x, self._scale, self._dirs, self._line, self._w, self._b, self._shapes, self._acts, self._low, self._high, out)
        return out


def _features(extractor: Any, obs_dim: int) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """(scale, direction indices, sight line (other, corners, k; k = 0: none)) of a supported extractor."""
    name = type(extractor).__name__
    if name == "FlattenExtractor":
        return np.ones(obs_dim), np.zeros(0, dtype=np.int64), np.zeros(3, dtype=np.int64)
    if name == "ScaledObs":
        scale = extractor.get_buffer("scale").detach().cpu().numpy().astype(np.float32).astype(np.float64)
        line = np.asarray(extractor.sightline if extractor.sightline is not None else (0, 0, 0), dtype=np.int64)
        return scale, np.asarray(extractor.directions, dtype=np.int64), line
    return None


def compile_actor(model: Any, deterministic: bool = True) -> ExactActor | None:
    """The `ExactActor` of an SB3 model, or None where it is not supported (module docstring)."""
    from gymnasium import spaces

    policy: Any = getattr(model, "policy", None)
    if not deterministic or type(policy).__name__ != "ActorCriticPolicy" or getattr(policy, "squash_output", True) \
            or not isinstance(model.action_space, spaces.Box) or not isinstance(model.observation_space, spaces.Box) \
            or type(getattr(policy, "action_dist", None)).__name__ != "DiagGaussianDistribution" \
            or len(model.observation_space.shape) != 1:
        return None
    extractor = policy.features_extractor if policy.share_features_extractor else policy.pi_features_extractor
    features = _features(extractor, int(model.observation_space.shape[0]))
    if features is None:
        return None
    layers: list[tuple[Any, int]] = []
    for module in list(policy.mlp_extractor.policy_net) + [policy.action_net]:
        kind = type(module).__name__
        if kind == "Linear" and module.bias is not None:
            layers.append((module, 0))
        elif kind in _ACTS and layers and layers[-1][1] == 0:
            layers[-1] = (layers[-1][0], _ACTS[kind])
        else:
            return None
    if type(policy.action_net).__name__ != "Linear":
        return None
    if not layers or layers[0][0].in_features != len(features[0]) + 2 * len(features[1]) + 5 * int(features[2][2]):
        return None  # the extractor makes features the kernel does not (their count says so)
    return ExactActor(model, features, layers)
