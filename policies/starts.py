"""Start positions: the env's seeded starts, one drawer with an acceptance predicate, and T*.

Every consumer that needs shared start positions (the tournament, training evaluation, the
stress test, the learned-policy report) draws them here, so that paired comparisons start
from identical positions and the finite-T* rule is written once:

* `sample_starts(env_kwargs, seeds)`: the env's own seeded random valid starts;
* `draw_starts(env_kwargs, seeds, accept)` (`draw_start` for one seed on a given env): per
  seed, the first start over the seed's deterministic redraws (`redraw_seed(seed, 0)`, `redraw_seed(seed, 1)`, ...) that `accept`
  takes; draw 0 is the env's own start of that seed;
* `corner_game(map)`: whether a map is the corner game, from its geometry (one convex wedge
  whose edges run to the bounds, `vistrack.envs.maps.wedge`), as the solver's `Corner`;
* `corner_t_star(start, corner, ...)`: T* of the corner game (paper §III) from a start on a
  corner map, the one T* helper; `finite_starts` is `draw_starts` with "T* is finite and the
  optimal plan realisable in the arena" as the predicate.

A start maps agent ids to (x, y) positions in m.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from vistrack.envs.errors import InputError
from vistrack.envs.state import TrackingMap

if TYPE_CHECKING:
    from vistrack.policies.corner import Corner

Start = dict[str, tuple[float, float]]
Starts = dict[int, Start]
PURSUER, EVADER = "pursuer_0", "evader_0"
_CORNERS: dict[Any, Corner] = {}  # Wedge -> its Corner (a handful of maps per process)


def _make_env(env_kwargs: Mapping[str, Any] | None) -> Any:
    from vistrack.envs.tracking import TrackingEnv

    return TrackingEnv(**dict(env_kwargs or {}))


def _positions(env: Any) -> Start:
    return {a: (float(p[0]), float(p[1])) for a, p in env.world_state().positions.items()}


def redraw_seed(seed: int, k: int) -> int:
    """The k-th redraw of a seed (k = 0: the seed itself), a deterministic, well-mixed integer."""
    return seed if k == 0 else int(np.random.SeedSequence((seed, k)).generate_state(1)[0])


def sample_starts(env_kwargs: Mapping[str, Any] | None, seeds: Iterable[int]) -> Starts:
    """The env's own seeded random valid start positions: seed -> {agent id: (x, y)}.

    Playing several line-ups with ``starts=sample_starts(...)`` gives them identical starts.
    """
    env = _make_env(env_kwargs)
    try:
        out: Starts = {}
        for seed in seeds:
            env.reset(seed=int(seed))
            out[int(seed)] = _positions(env)
        return out
    finally:
        env.close()


def draw_start(env: Any, seed: int, accept: Callable[[Start], bool], max_draws: int = 1000,
               what: str = "an accepted start") -> Start:
    """The first start of `env` over `redraw_seed(seed, 0, 1, ...)` that `accept` takes (draw 0
    is the env's own start of `seed`); `env` is a `TrackingEnv`, left open.

    Raises:
        ValueError: "no {what} in {max_draws} draws of seed {seed}" when none is accepted.
    """
    for k in range(max_draws):
        env.reset(seed=redraw_seed(int(seed), k))
        pos = _positions(env)
        if accept(pos):
            return pos
    raise InputError(f"no {what} in {max_draws} draws of seed {seed}")


def draw_starts(env_kwargs: Mapping[str, Any] | None, seeds: Iterable[int], accept: Callable[[Start], bool],
                max_draws: int = 1000, what: str = "an accepted start") -> Starts:
    """`draw_start` for every seed, on one env built from `env_kwargs`: seed -> start."""
    env = _make_env(env_kwargs)
    try:
        return {int(seed): draw_start(env, int(seed), accept, max_draws, what) for seed in seeds}
    finally:
        env.close()


def corner_game(tmap: TrackingMap) -> Corner | None:
    """The corner of a map that is the corner game, as the solver's `Corner` (its frame), else None.

    Decided by the map's geometry alone (`vistrack.envs.maps.wedge.find_wedge`: one convex
    wedge whose edges run to the bounds), never by its params.
    """
    from vistrack.envs.maps.wedge import find_wedge
    from vistrack.policies.corner import Corner

    wedge = find_wedge(tmap)
    if wedge is None:
        return None
    corner = _CORNERS.get(wedge)
    if corner is None:
        corner = _CORNERS[wedge] = Corner(np.array(wedge.vertex), np.array(wedge.edge0), np.array(wedge.edge1))
    return corner


def corner_t_star(start: Mapping[str, Any], corner: Corner, v_p: float, v_e: float) -> float:
    """T* (s) of the corner game from `start` ({"pursuer_0": p, "evader_0": e}, world frame)
    around `corner` (`corner_game(map)`; `vistrack.policies.corner.solve`; inf: the pursuer wins)."""
    from vistrack.policies.corner import solve

    p, e = corner.to_local(np.asarray(start[PURSUER])), corner.to_local(np.asarray(start[EVADER]))
    return float(solve(p, e, wedge_angle=corner.wedge_angle, v_p=v_p, v_e=v_e).time)


def finite_starts(env_kwargs: Mapping[str, Any], seeds: Iterable[int], corner: Corner, v_p: float,
                  v_e: float, max_draws: int = 1000) -> tuple[Starts, dict[int, float]]:
    """`draw_starts` with "T* is finite (the evader can win) and the optimal plan is realisable"
    as the predicate; returns (seed -> start, seed -> its T*).

    Realisable (`vistrack.policies.corner_arena.plan_realisable`, the stress test's rule): the
    pursuer's optimal trajectory stays inside the map's bounds and a radius away from the
    obstacle. The solver's game is in the unbounded plane with point players; from a start whose
    plan runs into a wall of the arena (e.g. a pursuer near the top edge whose class-1 run heads
    up) the env's pursuer cannot carry it out, T* is not a guarantee there, and a ratio of
    tracking time to T* below 1 would be read as a broken one (the 60-episode default tournament
    had 6 such starts of 60 on the corner map: 0.72 T* against `tangent` from seed 19).

    Raises:
        ValueError: when no draw of a seed qualifies (the pursuer wins almost everywhere).
    """
    from vistrack.policies.corner import solve
    from vistrack.policies.corner_arena import plan_realisable

    solved: dict[tuple[float, ...], tuple[float, bool]] = {}
    env = _make_env(env_kwargs)
    tmap, radius = env.map, float(env.config.radius)

    def judge(start: Start) -> tuple[float, bool]:
        key = (*start[PURSUER], *start[EVADER])
        if key not in solved:
            p, e = corner.to_local(np.asarray(start[PURSUER])), corner.to_local(np.asarray(start[EVADER]))
            sol = solve(p, e, wedge_angle=corner.wedge_angle, v_p=v_p, v_e=v_e)
            ok = math.isfinite(sol.time) and (sol.strategy == "star" or plan_realisable(sol, corner, tmap, radius))
            solved[key] = (float(sol.time), ok)
        return solved[key]

    try:
        starts = {int(seed): draw_start(env, int(seed), lambda st: judge(st)[1], max_draws,
                                        what="start with finite T* and a realisable plan") for seed in seeds}
    finally:
        env.close()
    return starts, {seed: judge(st)[0] for seed, st in starts.items()}
