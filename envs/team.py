"""The rewards of the team game (several evaders, `n_evaders` > 1; see `vistrack.envs.tracking`).

Zero-sum per evader: each evader's reward is its own, every pursuer gets minus the sum of the
evaders' rewards of the step (the pursuers share the team reward).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def team_rewards(reward: str, dt: float, agents: Sequence[str], gone: np.ndarray, tracked: np.ndarray,
                 truncated: bool) -> dict[str, float]:
    """Every agent's reward of one step.

    Args:
        reward: "zero_sum" (an evader still seen after the step gets -dt, every pursuer +dt per
            such evader) or "sparse" (an evader gets +1 the step it escapes and -1 if still
            tracked at the truncation).
        dt: control period in s.
        agents: the agents in the episode when the step began ("evader_k" is evader k).
        gone: (m,) bool, evader k escaped at this step.
        tracked: (m,) bool, evader k was in the episode and is still seen after the step.
        truncated: the step limit was reached.
    """
    if reward == "zero_sum":
        per = np.where(tracked, -dt, 0.0)
    else:
        per = np.where(gone, 1.0, -1.0 if truncated else 0.0) * (gone | tracked)
    team = -float(per.sum())
    return {a: float(per[int(a.rsplit("_", 1)[1])]) if a.startswith("evader") else team for a in agents}
