"""The corner pursuer (`vistrack.policies.corner_pursuer.CornerPursuer`) on the corner map, for all
worlds at once, with the scalar policy's actions and plans.

Frames: world coordinates of `vistrack.envs.batch.snapshot`; plans in the solver frame of the
map's `Corner` (`exact_corner`), straight plans' targets in the canonical frame (the pursuer in U,
after the mirror; `CornerSolution._target`). Per world a plan is one of

* none;
* straight (the race to S*, class 1, stored as arrays: the canonical start and target, the
  run's length, whether it is mirrored, T*, the episode time it was solved at, realisable);
* an object: the scalar solver's `CornerSolution` (class 2: its ride has no closed form).

Per step, as the scalar `CornerPursuer._step` does world by world: the plan's drift and end for
every world with a plan (arrays for straight plans), committed winning plans followed, the others
re-solved: `corner.rows.solve_rows` gives `solve`'s own answer for every world whose optimal plan
is a straight run, in one call, and only the rest (class 2, a player on the obstacle's boundary,
a solver error) goes to the scalar `solve_memo` world by world. Realisability
(`corner_arena.plan_realisable`) of the new straight plans is decided for all of them at once
with the scalar function's arithmetic (the segments' clearance in one `segment_clearance` call),
and the command is the chord to the plan's next position, as arrays. Each world's action equals
the scalar policy's, bit for bit, from the same history (`tests/policies/test_batch_corner_map.py`).
"""

from __future__ import annotations

import math
import warnings
from typing import TYPE_CHECKING

import numpy as np

from vistrack.policies.batch.base import agent_index, nearest, pick
from vistrack.policies.corner import Corner, CornerSolution
from vistrack.policies.corner.grid import HIDDEN, STAR
from vistrack.policies.corner.rows import FALLBACK, RowSolutions, mirror_points, solve_rows
from vistrack.policies.corner_arena import ARENA_TOL, plan_realisable
from vistrack.policies.corner_pursuer import _chord, solve_memo, star_heading
from vistrack.policies.map_corners import MapCorners, inside_obstacle, segment_clearance

if TYPE_CHECKING:
    from vistrack.envs.batch.snapshot import BatchWorldState

NONE, STRAIGHT, OBJECT = 0, 1, 2


class CornerMapPlans:
    """Per-world plans of the corner pursuer on the corner map (see the module docstring)."""

    def __init__(self, agent: str, commit: bool) -> None:
        self.agent, self.commit = agent, commit
        self.theta = 0.0
        self._raw = np.zeros(0, dtype=bool)
        self.resize(0)

    def resize(self, b: int) -> None:
        self.kind = np.zeros(b, dtype=np.int64)
        self.t0 = np.zeros(b)
        self.time = np.zeros(b)
        self.realisable = np.zeros(b, dtype=bool)
        self.start = np.zeros((b, 2))     # canonical start (mirror applied) of a straight plan
        self.target = np.zeros((b, 2))    # canonical target
        self.length = np.zeros(b)
        self.mirrored = np.zeros(b, dtype=bool)
        self.v_p = np.ones(b)
        self.objects: list[CornerSolution | None] = [None] * b
        self.solver_errors = np.zeros(b, dtype=np.int64)

    def clear(self, rows: np.ndarray) -> None:
        """New episodes in `rows`: no plan (the scalar `reset`)."""
        self.kind[rows] = NONE
        for i in rows:
            self.objects[int(i)] = None

    # ----------------------------------------------------------------- straight plans as arrays

    def _position(self, rows: np.ndarray, t: np.ndarray) -> np.ndarray:
        """`CornerSolution.position(t)` of the straight plans of `rows` (local frame)."""
        length = self.length[rows]
        with np.errstate(invalid="ignore", divide="ignore"):
            frac = np.where(length == 0, 1.0, np.minimum(self.v_p[rows] * np.maximum(t, 0.0) / length, 1.0))
        q = self.start[rows] + frac[:, None] * (self.target[rows] - self.start[rows])
        mir = self.mirrored[rows]
        if mir.any():
            q[mir] = mirror_points(q[mir], self.theta)
        return q

    def _end_time(self, rows: np.ndarray) -> np.ndarray:
        time = self.time[rows]
        return np.where(np.isfinite(time), time, self.length[rows] / self.v_p[rows])

    # ----------------------------------------------------------------- one step

    def act(self, state: BatchWorldState, rows: np.ndarray, corner: Corner) -> np.ndarray:
        """(len(rows), 2) float32 actions of the corner pursuer in worlds `rows`."""
        b = state.num_envs
        if len(self.kind) != b:
            self.resize(b)
        self.theta = corner.wedge_angle
        k = agent_index(state, self.agent)
        pos = state.positions[rows]
        p = pos[:, k]
        ev = nearest(pos, p, state.evaders, state.in_play[rows])
        e = pick(pos, ev)
        v_p = float(state.max_speeds[k])
        dt = float(state.dt)
        now = state.time[rows].astype(np.float64)
        p_loc, e_loc = corner.to_local(p), corner.to_local(e)
        cmd = np.zeros((len(rows), 2))
        self._raw = np.zeros(len(rows), dtype=bool)  # the scalar policy's literal zeros (not rotated)
        follow = np.zeros(len(rows), dtype=bool)   # follow the (kept or new) plan
        self._check_plans(rows, p_loc, now, follow)
        todo = np.flatnonzero(~follow)
        for j in np.unique(ev[todo]):  # one solve per evader speed (one evader on the corner map)
            sel = todo[ev[todo] == j]
            self._solve(state, corner, rows, sel, p_loc, e_loc, now, v_p, float(state.max_speeds[j]), cmd, follow)
        f = np.flatnonzero(follow)
        if len(f):
            cmd[f] = self._follow(rows[f], p_loc[f], now[f], v_p, dt, f)
        world = corner.vec_to_world(cmd)
        world[self._raw] = 0.0
        return np.clip(world, -1.0, 1.0).astype(np.float32)

    def _check_plans(self, rows: np.ndarray, p_loc: np.ndarray, now: np.ndarray, follow: np.ndarray) -> None:
        """Drop plans the pursuer left (drift) or that ended; mark committed winning plans to follow."""
        kind = self.kind[rows]
        scale = 1e-6 * np.maximum(1.0, np.hypot(p_loc[:, 0], p_loc[:, 1]))
        s = np.flatnonzero(kind == STRAIGHT)
        if len(s):
            elapsed = now[s] - self.t0[rows[s]]
            q = self._position(rows[s], elapsed)
            drift = np.hypot(q[:, 0] - p_loc[s, 0], q[:, 1] - p_loc[s, 1])
            finished = (elapsed >= self._end_time(rows[s])) & np.isfinite(self.time[rows[s]])
            drop = (drift > scale[s]) | finished
            self.kind[rows[s[drop]]] = NONE
            keep = s[~drop & np.isinf(self.time[rows[s]])] if self.commit else s[:0]
            follow[keep] = True
        for r in np.flatnonzero(kind == OBJECT):
            i = int(rows[r])
            sol = self.objects[i]
            assert sol is not None
            elapsed = float(now[r] - self.t0[i])
            drift = np.hypot(*(np.asarray(sol.position(elapsed)) - p_loc[r]))
            finished = elapsed >= sol.end_time() and math.isfinite(sol.time)
            if drift > 1e-6 * max(1.0, float(np.hypot(*p_loc[r]))) or finished:
                self.kind[i], self.objects[i] = NONE, None
            elif self.commit and math.isinf(sol.time):
                follow[r] = True

    def _solve(self, state: BatchWorldState, corner: Corner, rows: np.ndarray, sel: np.ndarray, p_loc: np.ndarray,
               e_loc: np.ndarray, now: np.ndarray, v_p: float, v_e: float, cmd: np.ndarray,
               follow: np.ndarray) -> None:
        """Re-solve worlds `sel` (indices into rows): adopt, hold or head for S* as `_step` does."""
        theta = corner.wedge_angle
        sol = solve_rows(p_loc[sel], e_loc[sel], wedge_angle=theta, v_p=v_p, v_e=v_e)
        star = sel[sol.code == STAR]
        self._drop(rows[star])  # holds still
        self._raw[star] = True
        for r in sel[sol.code == HIDDEN]:
            self._drop(rows[[r]])
            cmd[r] = star_heading(p_loc[r], theta)
        straight = np.flatnonzero((sol.code != FALLBACK) & (sol.code != STAR) & (sol.code != HIDDEN))
        if len(straight):
            self._adopt_straight(state, corner, rows, sel[straight], p_loc, now, v_p, sol, straight, follow)
        for r in sel[sol.code == FALLBACK]:
            self._solve_scalar(state, corner, rows, int(r), p_loc, e_loc, now, v_p, v_e, cmd, follow)

    def _drop(self, worlds: np.ndarray) -> None:
        self.kind[worlds] = NONE
        for i in worlds:
            self.objects[int(i)] = None

    def _adopt_straight(self, state: BatchWorldState, corner: Corner, rows: np.ndarray, idx: np.ndarray,
                        p_loc: np.ndarray, now: np.ndarray, v_p: float, sol: RowSolutions, which: np.ndarray,
                        follow: np.ndarray) -> None:
        """New straight plans for worlds idx (their solutions `which` of `sol`): realisable ones are
        adopted; the others only where the current plan is missing or not realisable either."""
        start = p_loc[idx].copy()
        mir = sol.mirrored[which]
        if mir.any():
            start[mir] = mirror_points(start[mir], corner.wedge_angle)
        target = sol.target[which]
        d = target - start
        length = np.hypot(d[:, 0], d[:, 1])
        time = sol.time[which]
        end = np.where(np.isfinite(time), time, length / v_p)
        with np.errstate(invalid="ignore", divide="ignore"):
            frac = np.where(length == 0, 1.0, np.minimum(v_p * np.maximum(end, 0.0) / length, 1.0))
        last = start + frac[:, None] * d
        first = np.where((length == 0)[:, None], start + d, start + 0.0 * d)
        if mir.any():
            first[mir], last[mir] = mirror_points(first[mir], corner.wedge_angle), mirror_points(last[mir],
                                                                                               corner.wedge_angle)
        ok = straight_realisable(first, last, corner, state, float(state.radius))
        worlds = rows[idx]
        current_ok = (self.kind[worlds] != NONE) & self.realisable[worlds]
        take = ok | ~current_ok
        w = worlds[take]
        self.kind[w], self.t0[w], self.time[w], self.realisable[w] = STRAIGHT, now[idx[take]], time[take], ok[take]
        self.start[w], self.target[w], self.length[w] = start[take], target[take], length[take]
        self.mirrored[w], self.v_p[w] = mir[take], v_p
        for i in w:
            self.objects[int(i)] = None
        follow[idx] = True  # the new plan, or the kept (realisable) one

    def _solve_scalar(self, state: BatchWorldState, corner: Corner, rows: np.ndarray, r: int, p_loc: np.ndarray,
                      e_loc: np.ndarray, now: np.ndarray, v_p: float, v_e: float, cmd: np.ndarray,
                      follow: np.ndarray) -> None:
        """World rows[r] with the scalar solver (`CornerPursuer._step` from its solve on)."""
        i, theta = int(rows[r]), corner.wedge_angle
        try:
            sol = solve_memo(p_loc[r], e_loc[r], wedge_angle=theta, v_p=v_p, v_e=v_e)
        except ValueError:  # a player on the obstacle boundary up to roundoff
            cmd[r] = star_heading(p_loc[r], theta)
            return
        except RuntimeError as exc:
            self.solver_errors[i] += 1
            warnings.warn(f"corner pursuer: {exc}; heading for S* instead", RuntimeWarning, stacklevel=2)
            if self.kind[i] != NONE:
                follow[r] = True
            else:
                cmd[r] = star_heading(p_loc[r], theta)
            return
        if sol.strategy in ("star", "hidden"):
            self._drop(np.array([i]))
            if sol.strategy == "star":
                self._raw[r] = True
            else:
                cmd[r] = star_heading(p_loc[r], theta)
            return
        ok = plan_realisable(sol, corner, state.map, float(state.radius))
        if ok or self.kind[i] == NONE or not self.realisable[i]:
            self.kind[i], self.objects[i], self.t0[i], self.time[i], self.realisable[i] = OBJECT, sol, now[r], \
                sol.time, ok
        follow[r] = True

    def _follow(self, worlds: np.ndarray, p_loc: np.ndarray, now: np.ndarray, v_p: float, dt: float,
                at: np.ndarray) -> np.ndarray:
        """`CornerPursuer._follow` (local commands) for each world's plan (`at`: their rows)."""
        out = np.zeros((len(worlds), 2))
        elapsed = now - self.t0[worlds]
        kind = self.kind[worlds]
        s = np.flatnonzero(kind == STRAIGHT)
        if len(s):
            ended = elapsed[s] >= self._end_time(worlds[s])
            self._raw[at[s[ended]]] = True
            live = s[~ended]
            q = self._position(worlds[live], elapsed[live] + dt)
            c = (q - p_loc[live]) / (v_p * dt)
            n = np.hypot(c[:, 0], c[:, 1])
            with np.errstate(invalid="ignore", divide="ignore"):
                out[live] = np.where((n > 1.0)[:, None], c / n[:, None], c)
        for r in np.flatnonzero(kind == OBJECT):
            sol = self.objects[int(worlds[r])]
            assert sol is not None
            if elapsed[r] < sol.end_time():
                out[r] = _chord(sol, p_loc[r], float(elapsed[r]) + dt, v_p, dt)
            else:
                self._raw[at[r]] = True
        return out


def straight_realisable(first: np.ndarray, last: np.ndarray, corner: Corner, state: BatchWorldState,
                        radius: float) -> np.ndarray:
    """`plan_realisable` of straight plans from `first` to `last` (local frame), one per row, with
    its arithmetic (polyline = the two end points, no stray margin)."""
    n = len(first)
    pts = corner.to_world(np.stack([first, last], axis=1).reshape(-1, 2)).reshape(n, 2, 2)
    slack = ARENA_TOL * np.maximum(1.0, np.abs(pts).reshape(n, 4).max(axis=1))
    need = radius + 0.0 - slack
    ok = np.ones(n, dtype=bool)
    bounds = state.map.bounds
    if bounds is not None:
        x0, y0, x1, y1 = bounds
        x, y = pts[..., 0], pts[..., 1]
        inside = (x >= x0 + need[:, None]) & (x <= x1 - need[:, None]) & (y >= y0 + need[:, None]) \
            & (y <= y1 - need[:, None])
        ok &= inside.all(axis=1)
    mc = MapCorners.of(state.map)
    clear = segment_clearance(pts[:, 0], pts[:, 1], mc)
    ok &= clear >= need
    ok &= ~inside_obstacle(pts.reshape(-1, 2), mc).reshape(n, 2).any(axis=1)
    return ok
