"""A matchup's most telling episodes: those the report draws as GIFs (and batch tasks record).

In this order: the evader's best (the lowest ratio to T* on corner maps, else the shortest
tracking time), the median (lower median by tracking time), the pursuer's best (the longest),
then the rest by the first order; ties by seed.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any


def telling(rows: Sequence[dict[str, Any]], k: int) -> list[tuple[dict[str, Any], str]]:
    """A matchup's `k` most telling episodes with the reason (see the module docstring)."""
    if k <= 0 or not rows:
        return []
    corner = all(r.get("ratio") is not None for r in rows)
    first = sorted(rows, key=lambda r: (float(r["ratio"]) if corner else float(r["tracking_time"]), int(r["seed"])))
    by_time = sorted(rows, key=lambda r: (float(r["tracking_time"]), int(r["seed"])))
    ranked = [(first[0], "lowest ratio to T*" if corner else "shortest episode"),
              (by_time[(len(by_time) - 1) // 2], "median episode"), (by_time[-1], "longest episode")]
    ranked += [(r, "next lowest ratio to T*" if corner else "next shortest") for r in first[1:]]
    out: list[tuple[dict[str, Any], str]] = []
    for row, why in ranked:
        if len(out) < k and all(int(row["seed"]) != int(r["seed"]) for r, _ in out):
            out.append((row, why))
    return out


def ratio(tracking_time: float, t_star: float | None, horizon: float) -> float | None:
    """tracking time / min(T*, horizon) (None off corner maps or for T* = 0: a hidden start)."""
    if t_star is None or not t_star > 0:
        return None
    return float(tracking_time) / min(t_star, horizon)
