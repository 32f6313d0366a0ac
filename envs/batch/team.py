"""The team game in the batch (``n_evaders`` = m > 1): who leaves, rewards, flags and infos, per world.

The rules are the scalar env's (`vistrack.envs.tracking`, "Several evaders"; `vistrack.envs.team`),
with a leading world axis. Agent axis: ``pursuer_0..n-1`` then ``evader_0..m-1``. After the move
of a step, in every live world:

* evader k leaves the step no pursuer sees it (``gone``); from then on its body stands where it
  escaped (velocity 0), it is seen by no one (its rows and columns of the LOS matrix are False,
  the diagonal included, as in the scalar env), its actions are ignored and not checked, and its
  reward is 0;
* the episode ends when every evader has left (the pursuers are terminated) or at ``max_cycles``
  (every agent still in it is truncated).

Flags per agent (B,): a pursuer's termination is the team's (every evader left); evader k's is
True from the step it left until its world's episode ends (the scalar env drops it from `agents`
instead; here its rows stay). Truncation: for every agent still in the episode at the step limit.

Infos per agent (arrays over worlds): "visible", "time", "winner", "broke_at" as in the scalar
team env (an evader's own, a pursuer's the team's: "winner" the team's outcome, "broke_at" where
the first evader escaped; NaN until then, where the scalar env reports (0, 0)), plus
"tracked_times" (B, m) s and "escaped" (B, m) bool.
"""

from __future__ import annotations

import numpy as np

from vistrack.envs.infos import WINNER_EVADER, WINNER_NONE, WINNER_PURSUER


class TeamBook:
    """Who has left in each world, each evader's tracked steps and where it escaped.

    Args:
        num_envs: B.
        n: pursuers.
        m: evaders.
    """

    def __init__(self, num_envs: int, n: int, m: int) -> None:
        self.n, self.m = n, m
        self.escaped = np.zeros((num_envs, m), dtype=bool)
        self.tracked = np.zeros((num_envs, m), dtype=np.int64)    # steps after which evader k was seen
        self.broke = np.full((num_envs, m, 2), np.nan)            # where evader k escaped
        self.first = np.full((num_envs, 2), np.nan)               # where the first evader escaped

    def start(self, rows: np.ndarray) -> None:
        """New episodes in worlds `rows`."""
        self.escaped[rows] = False
        self.tracked[rows] = 0
        self.broke[rows] = np.nan
        self.first[rows] = np.nan

    def live(self, active: np.ndarray) -> np.ndarray:
        """(B, A) bool: agents that act in this step (pursuers of live worlds, evaders still in)."""
        out = np.repeat(active[:, None], self.n + self.m, axis=1)
        out[:, self.n:] &= ~self.escaped
        return out

    def after_move(self, live_rows: np.ndarray, pos: np.ndarray, vel: np.ndarray, los: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
        """Applies one step's sight in worlds `live_rows` (LOS already computed there, in place in
        `los`): who leaves, tracked steps, escaped bodies stopped and unseen.

        Returns:
            gone: (B, m) bool, evader k left at this step.
            tracked: (B, m) bool, evader k was in and is still seen after the step.
        """
        n, b = self.n, len(self.escaped)
        live = np.zeros(b, dtype=bool)
        live[live_rows] = True
        before = ~self.escaped & live[:, None]
        seen = los[:, :n, n:].any(axis=1)
        gone = before & ~seen
        tracked = before & seen
        self.tracked += tracked
        w, k = np.nonzero(gone)
        self.broke[w, k] = pos[w, n + k]
        fresh = gone.any(axis=1) & ~self.escaped.any(axis=1)
        if fresh.any():  # the first evader to leave: the lowest index among those leaving together
            first_k = np.argmax(gone[fresh], axis=1)
            self.first[fresh] = pos[np.flatnonzero(fresh), n + first_k]
        self.escaped |= gone
        out = live[:, None] & self.escaped
        vel[:, n:][out] = 0.0
        for j in range(self.m):
            rows = np.flatnonzero(out[:, j])
            if len(rows):
                los[rows, n + j, :] = False
                los[rows, :, n + j] = False
        return gone, tracked

    def rewards(self, reward: str, dt: float, gone: np.ndarray, tracked: np.ndarray,
                truncated: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(per-evader (B, m), team (B,)) rewards of the step: `vistrack.envs.team.team_rewards`
        row by row, with the same float operations."""
        if reward == "zero_sum":
            per = np.where(tracked, -dt, 0.0)
        else:
            per = np.where(gone, 1.0, np.where(truncated[:, None], -1.0, 0.0)) * (gone | tracked)
        per = np.ascontiguousarray(per)
        return per, -per.sum(axis=1)  # numpy's pairwise sum along each row: the scalar env's per.sum()

    def flags(self, ended_team: np.ndarray, truncated: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(terminated, truncated) (B, A) per agent after the step (see the module docstring)."""
        n = self.n
        term = np.empty((len(truncated), n + self.m), dtype=bool)
        term[:, :n] = ended_team[:, None]
        term[:, n:] = self.escaped
        trunc = truncated[:, None] & ~term
        return term, trunc

    def infos(self, agents: list[str], los: np.ndarray, time: np.ndarray, dt: float, team_winner: np.ndarray,
              truncated: np.ndarray) -> dict[str, dict[str, np.ndarray]]:
        """Every agent's infos (arrays over worlds; see the module docstring)."""
        n = self.n
        seen = los[:, :n, n:]                                  # escaped evaders: False already
        ev_win = np.where(self.escaped, WINNER_EVADER,
                          np.where(truncated[:, None], WINNER_PURSUER, WINNER_NONE)).astype(np.int8)
        tracked_times = self.tracked * dt
        out: dict[str, dict[str, np.ndarray]] = {}
        for k, a in enumerate(agents):
            info: dict[str, np.ndarray]
            if k < n:
                info = {"visible": np.asarray(seen[:, k].any(axis=1)), "winner": team_winner,
                        "broke_at": self.first.copy()}
            else:
                j = k - n
                info = {"visible": np.asarray(seen[:, :, j].any(axis=1)), "winner": ev_win[:, j].copy(),
                        "broke_at": self.broke[:, j].copy()}
            info.update(time=time, tracked_times=tracked_times, escaped=self.escaped.copy())
            out[a] = info
        return out


def team_winner(all_gone: np.ndarray, truncated: np.ndarray) -> np.ndarray:
    """(B,) int8: the pursuers' `WINNER_*` code."""
    return np.where(all_gone, WINNER_EVADER, np.where(truncated, WINNER_PURSUER, WINNER_NONE)).astype(np.int8)
