"""The bookkeeping of a batched step after the move, compiled: step counts, episode ends,
rewards, winners and the infos' arrays of every world in one pass (one evader).

Same rules and the same float64 operations as the numpy form they replace (and as the scalar
env, `vistrack.envs.tracking`): world w, if active, counts one more step; it is terminated when
no pursuer sees the evader, truncated when it is not and its step count reached its horizon;
the zero-sum reward is dt per step (0 at the termination step and in frozen worlds), the sparse
one -1 at termination and +1 at truncation. The elapsed fraction is ``step / horizon`` and the
time ``step * dt``, as numpy computes them from the int64 counts. Agents 0..n-1 are the pursuers,
agent n the evader.

A torch or JAX port: every line is an elementwise array operation over worlds.
"""

from __future__ import annotations

import numpy as np

from vistrack.envs.batch.kernel import kernel
from vistrack.envs.infos import WINNER_EVADER, WINNER_NONE, WINNER_PURSUER

REWARD_CALLABLE = 2
"""The code of a callable reward: not computed here (the env calls it)."""
REWARD_CODES = {"zero_sum": 0, "sparse": 1}


@kernel
def outcome(los, n, active, steps, cycles, pos, dt, reward_code, terminated, truncated, ended, winner,
            broke_at, visible, reward, elapsed, time):  # pragma: no cover - compiled
    """In place: steps (B,) += 1 where active; writes terminated, truncated, ended (B,) bool,
    winner (B,) int8 (the `vistrack.envs.infos` codes: running, the pursuers' (truncated), the
    evader's (terminated)),
    broke_at (B, 2) (the evader's position where sight broke, NaN elsewhere), visible (n + 1, B)
    (agent-major: pursuer k: it sees the evader; the evader: it was not lost this step and some
    pursuer sees it), reward (B,) the pursuers' reward (codes of `REWARD_CODES`; untouched for code 2),
    elapsed (B,) step / horizon and time (B,) step * dt."""
    for w in range(len(active)):
        on = active[w]
        if on:
            steps[w] += 1
        seen = False
        for k in range(n):
            v = los[w, n, k]
            visible[k, w] = v
            seen = seen or v
        term = on and not seen
        trunc = on and not term and steps[w] >= cycles[w]
        terminated[w], truncated[w], ended[w] = term, trunc, term or trunc
        visible[n, w] = seen and not term
        winner[w] = WINNER_EVADER if term else (WINNER_PURSUER if trunc else WINNER_NONE)
        if term:
            broke_at[w, 0], broke_at[w, 1] = pos[w, n, 0], pos[w, n, 1]
        else:
            broke_at[w, 0], broke_at[w, 1] = np.nan, np.nan
        if reward_code == 0:
            reward[w] = 0.0 if term or not on else dt
        elif reward_code == 1:
            reward[w] = -1.0 if term else (1.0 if trunc else 0.0)
        elapsed[w] = steps[w] / cycles[w]
        time[w] = steps[w] * dt
