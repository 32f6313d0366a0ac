"""The env's info dicts: one fixed, numeric schema for every agent from reset() on.

Keys and meaning are documented on the env's doc page (`vistrack.envs.tracking`, "Infos"):
"visible" (bool), "time" (float, s), "winner" (int code below), "broke_at" ((2,) float64, world
frame in m; (0, 0) until LOS breaks).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

WINNER_NONE, WINNER_PURSUER, WINNER_EVADER = 0, 1, 2
"""`info["winner"]` codes: the episode runs / the pursuers kept sight to the end / LOS broke."""
WINNER_NAMES = ("none", "pursuer", "evader")
"""`WINNER_NAMES[info["winner"]]`: the readable name of a winner code."""


def info_dicts(agents: Sequence[str], seen: np.ndarray, evader_visible: bool, time: float, winner: int,
               broke_at: np.ndarray | None) -> dict[str, dict[str, Any]]:
    """Every agent's info dict, as fresh objects (mutating one changes no other, nor the env).

    Args:
        agents: the agents, pursuers first (in index order) and the evader last.
        seen: (n_pursuers,) bool, whether each pursuer sees the evader.
        evader_visible: the evader's "visible" (some pursuer sees it).
        time: elapsed time in s.
        winner: a `WINNER_*` code.
        broke_at: the evader's position when LOS broke, or None while it holds.
    """
    broke = np.zeros(2) if broke_at is None else broke_at
    n = len(seen)
    return {a: {"visible": bool(seen[i]) if i < n else evader_visible, "time": time, "winner": winner,
                "broke_at": broke.copy()}
            for i, a in enumerate(agents)}
