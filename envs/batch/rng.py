"""Per-world random streams: numpy's PCG64 for B generators at once, vectorised.

World i of a batched env seeded with `seed` owns the stream of ``np.random.PCG64(seed + i)``
(Gymnasium's vector-env convention, and what `gymnasium.utils.seeding.np_random(seed + i)`
builds for the scalar env): `PCG64Streams.uniform` returns, for any subset of worlds, the next
numbers of their own streams, exactly the doubles numpy's `Generator.uniform` would draw from
each. So world i draws exactly the starts that `TrackingEnv.reset(seed=seed + i)` draws, and
after an episode ends exactly those of the scalar env's next `reset()`, however many worlds
share the batch and whenever the others reset.

PCG64 (O'Neill's XSL-RR 128/64, numpy's default): a 128-bit LCG state s <- s * M + inc, output
rotr64(hi(s) ^ lo(s), hi(s) >> 58) of the new state; a double is (out >> 11) * 2^-53. The
128-bit product is computed in 32-bit limbs on uint64 arrays (numpy wraps modulo 2^64). `uniform`
runs the same integer steps in a compiled loop over the rows (numba's uint64 arithmetic wraps
modulo 2^64 too); `uniform_numpy` is the array form, kept as its reference (equal bit for bit).
"""

from __future__ import annotations

from collections.abc import Sequence

import numba
import numpy as np

MULT = 0x2360ED051FC65DA44385DF649FCCF645  # PCG_DEFAULT_MULTIPLIER_128
_M32 = np.uint64(0xFFFFFFFF)
_MH, _ML = np.uint64(MULT >> 64), np.uint64(MULT & 0xFFFFFFFFFFFFFFFF)
_S32, _S58, _S11, _S64 = np.uint64(32), np.uint64(58), np.uint64(11), np.uint64(64)
_TO_DOUBLE = 1.0 / 9007199254740992.0  # 2^-53


def _mul64(a: np.ndarray, b: np.uint64) -> tuple[np.ndarray, np.ndarray]:
    """(hi, lo) of the full 128-bit products a * b (uint64 arrays)."""
    a0, a1 = a & _M32, a >> _S32
    b0, b1 = b & _M32, b >> _S32
    p00, p01, p10, p11 = a0 * b0, a0 * b1, a1 * b0, a1 * b1
    mid = (p00 >> _S32) + (p01 & _M32) + (p10 & _M32)
    lo = (p00 & _M32) | (mid << _S32)
    hi = p11 + (p01 >> _S32) + (p10 >> _S32) + (mid >> _S32)
    return hi, lo


_M63 = np.uint64(63)
_ONE, _ZERO = np.uint64(1), np.uint64(0)


@numba.njit(cache=True, inline="always")
def _mul64_one(a, b):  # pragma: no cover - compiled
    """`_mul64` of one uint64 (the same limb steps)."""
    a0, a1 = a & _M32, a >> _S32
    b0, b1 = b & _M32, b >> _S32
    p00, p01, p10, p11 = a0 * b0, a0 * b1, a1 * b0, a1 * b1
    mid = (p00 >> _S32) + (p01 & _M32) + (p10 & _M32)
    return p11 + (p01 >> _S32) + (p10 >> _S32) + (mid >> _S32), (p00 & _M32) | (mid << _S32)


@numba.njit(cache=True)
def _uniform(hi, lo, inc_hi, inc_lo, rows, low, span, out):  # pragma: no cover - compiled
    """out[k, j] = low[j] + span[j] * (next double of generator rows[k]), j in order."""
    for k in range(len(rows)):
        i = rows[k]
        for j in range(len(low)):
            sh, sl = hi[i], lo[i]
            h, lw = _mul64_one(sl, _ML)
            h = h + sh * _ML + sl * _MH
            new_lo = lw + inc_lo[i]
            h = h + inc_hi[i] + (_ONE if new_lo < lw else _ZERO)
            hi[i], lo[i] = h, new_lo
            x = h ^ new_lo
            rot = h >> _S58
            u = (x >> rot) | (x << ((_S64 - rot) & _M63))
            out[k, j] = low[j] + span[j] * (np.float64(u >> _S11) * _TO_DOUBLE)


class PCG64Streams:
    """B independent PCG64 generators as arrays (picklable; `state` round-trips).

    Args:
        seeds: one seed (int, or None for fresh OS entropy) per world, as `np.random.PCG64` takes.
    """

    def __init__(self, seeds: Sequence[int | None]) -> None:
        states = [np.random.PCG64(s).state["state"] for s in seeds]
        self.hi = np.array([s["state"] >> 64 for s in states], dtype=np.uint64)
        self.lo = np.array([s["state"] & 0xFFFFFFFFFFFFFFFF for s in states], dtype=np.uint64)
        self.inc_hi = np.array([s["inc"] >> 64 for s in states], dtype=np.uint64)
        self.inc_lo = np.array([s["inc"] & 0xFFFFFFFFFFFFFFFF for s in states], dtype=np.uint64)

    def __len__(self) -> int:
        return len(self.hi)

    def next_uint64(self, rows: np.ndarray) -> np.ndarray:
        """Advances the generators `rows` (int index array) once; their 64-bit outputs."""
        sh, sl = self.hi[rows], self.lo[rows]
        hi, lo = _mul64(sl, _ML)
        hi = hi + sh * _ML + sl * _MH
        new_lo = lo + self.inc_lo[rows]
        hi = hi + self.inc_hi[rows] + (new_lo < lo).astype(np.uint64)
        self.hi[rows], self.lo[rows] = hi, new_lo
        x = hi ^ new_lo
        rot = hi >> _S58
        return (x >> rot) | (x << ((_S64 - rot) & np.uint64(63)))

    def random(self, rows: np.ndarray) -> np.ndarray:
        """The next double in [0, 1) of each generator of `rows`."""
        return (self.next_uint64(rows) >> _S11).astype(np.float64) * _TO_DOUBLE

    def uniform(self, rows: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
        """(len(rows), k): what ``Generator.uniform(low, high)`` with (k,) bounds draws from each
        generator: low[j] + (high[j] - low[j]) * next double, j in order (compiled)."""
        low = np.ascontiguousarray(low, dtype=np.float64).reshape(-1)
        span = np.ascontiguousarray(high, dtype=np.float64).reshape(-1) - low
        out = np.empty((len(rows), len(low)))
        _uniform(self.hi, self.lo, self.inc_hi, self.inc_lo, np.ascontiguousarray(rows, dtype=np.int64),
                 low, span, out)
        return out

    def uniform_numpy(self, rows: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
        """`uniform` in numpy array operations (the reference)."""
        span = high - low
        cols = [low[j] + span[j] * self.random(rows) for j in range(len(low))]
        return np.stack(cols, axis=1) if cols else np.zeros((len(rows), 0))

    def generator(self, i: int) -> np.random.Generator:
        """A numpy Generator in world i's current state (for tests and diagnostics)."""
        bg = np.random.PCG64()
        bg.state = {"bit_generator": "PCG64",
                    "state": {"state": (int(self.hi[i]) << 64) | int(self.lo[i]),
                              "inc": (int(self.inc_hi[i]) << 64) | int(self.inc_lo[i])},
                    "has_uint32": 0, "uinteger": 0}
        return np.random.Generator(bg)
