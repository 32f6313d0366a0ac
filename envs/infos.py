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


def team_info_dicts(agents: Sequence[str], evader_ids: Sequence[str], seen: np.ndarray,
                    escaped: np.ndarray, tracked_times: np.ndarray, time: float, team_winner: int,
                    evader_winners: np.ndarray, broke_at: np.ndarray, first_broke: np.ndarray | None
                    ) -> dict[str, dict[str, Any]]:
    """Every agent's info dict with several evaders (``n_evaders > 1``), as fresh objects.

    The four keys of `info_dicts`, per agent, plus two team keys for every agent:
    "tracked_times" ((m,) float64, s: each evader's tracked time so far, frozen once it
    escaped) and "escaped" ((m,) bool). A pursuer's "visible" is whether it sees at least one
    evader still in the episode, its "winner" the team's outcome and its "broke_at" where the
    first evader escaped; an evader's are its own.

    Args:
        agents: the agents to report, a subset of the possible agents in their order.
        evader_ids: the m evader ids in index order.
        seen: (n, m) bool, pursuer i sees evader k now (False for escaped evaders).
        escaped: (m,) bool.
        tracked_times: (m,) float64 s.
        time: elapsed time in s.
        team_winner: the pursuers' `WINNER_*` code.
        evader_winners: (m,) int codes, one per evader.
        broke_at: (m, 2) float64, where each evader escaped ((0, 0) until then).
        first_broke: where the first evader escaped, None while none has.
    """
    index = {e: k for k, e in enumerate(evader_ids)}
    first = np.zeros(2) if first_broke is None else first_broke
    out: dict[str, dict[str, Any]] = {}
    for a in agents:
        if a in index:
            k = index[a]
            info = {"visible": bool(seen[:, k].any()), "time": time, "winner": int(evader_winners[k]),
                    "broke_at": broke_at[k].copy()}
        else:
            i = int(a.rsplit("_", 1)[1])
            info = {"visible": bool(seen[i].any()), "time": time, "winner": team_winner,
                    "broke_at": first.copy()}
        info["tracked_times"] = tracked_times.copy()
        info["escaped"] = escaped.copy()
        out[a] = info
    return out
