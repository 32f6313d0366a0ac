"""The stress test of the corner pursuer's guarantee: play it against an evader from many starts.

Setting: the `corner` map (solver frame: wedge vertex at O, edges along polar angles 0 and
-theta_o; bounds [-10, 10]^2), pursuer speed v_p, evader speed v_e = speed_ratio * v_p, the
env's own seeded random mutually visible starts, drawn by `vistrack.policies.starts.draw_start`
with the acceptance rule below.
For every start, T* = T*(p0, e0) is the corner solver's guaranteed tracking time; then the
analytic "corner" pursuer plays the named evader with `vistrack.policies.play.play`.

Starts (`starts=`): "env" takes the env's random start of each seed (uniform free, mutually
visible positions in the bounds: at the default speeds most have T* = inf, and any escape
from those is a violation); "finite" (the default) also requires a finite T*, which is where
an evader can escape and the bound is tight; "infinite" requires T* = inf (the pursuer must
never lose sight; the star region itself excluded, so that it has to get there); "class2"
requires the optimal strategy to be class 2 (finite or not: the stage-1 run, the ride on l_t
and its exit are what is played; about 1-2% of env starts). A start that does not qualify is
redrawn from the seeds (seed, 1), (seed, 2), ... Either way the start must also be *realisable*: the
solver's optimal plan from it stays inside the arena's walls and at least one agent radius
from the obstacle (`vistrack.policies.corner_arena.plan_realisable`). The corner game is
played in the unbounded plane by point players; the env's arena has walls at +-10 m and disc
agents, and a plan that runs into a wall or through the vertex O cannot be carried out, so
the guarantee does not apply there. The report counts these redraws (`unrealisable`).

Per episode (times in s):

* escape time: the first step time at which LOS is broken, (steps + 1) * dt; inf when the
  pursuer won (the episode was truncated at the horizon).
* horizon: `horizon_factor` * R_e / v_e (+ 2 steps), R_e = |e0|. Any finite T* is at most
  R_e / v_e (then the disc reaches the corner), and a pursuer with T* = inf is in S* by then
  and holds still there, so nothing about the guarantee happens after R_e / v_e; the extra
  time only lets slow evaders finish their escapes for the ratio statistics.
* violation: LOS broken before T* - 2 dt (any escape when T* = inf): the guarantee failed.
* early: LOS broken before T* itself (stricter than a violation, reported separately).
* ratio: escape time / T* over the starts with finite T* (inf when the evader never escaped).
* solver_errors: solves that raised RuntimeError (the corner solver found no strategy: a
  solver bug), in the pursuer during the episode or for the start itself (then redrawn).

On the batch (`run_stress(cfg, batch=True)`, the default): the starts of `BATCH_CHUNK` seeds are
drawn as above, then played as one batch of worlds (`vistrack.policies.play_batch.play_batch`),
each world with its own horizon (`BatchTrackingEnv`'s per-world ``max_cycles``); the episodes
are the scalar path's, so every `StressEpisode`, and the summary, equals ``batch=False``'s
(``tests/baselines/test_stress_batch.py``). A policy whose batched form is not exact (a learned
model outside `vistrack.baselines.sb3.exact_forward`'s support) plays the scalar path. Solver
errors are counted per world: the batched corner pursuer keeps a (B,) `solver_errors` array (its
plans are per-world arrays, `vistrack.policies.batch.corner_map`), a scalar loop its copies'
counts; a pursuer form that keeps no per-world count hands the run back to the scalar path (its
first chunk replayed there), so that the count is never lost.

`run_stress` streams `StressEpisode`s; `StressSummary` folds them into the report whose
`to_dict()` has the keys episodes, violations, min_ratio, median_ratio, pursuer_wins (and
more: the ratio's 10/25/75/90th percentiles ratio_p10 ... ratio_p90, escaped_within_1.1 (share
of finite-T* starts escaped by 1.1 T*), early, finite_t_star, evader_wins, violation_seeds,
worst_seed, the settings).
Non-finite ratios are reported as None (JSON null) and mean "no escape".
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterator
from dataclasses import asdict, dataclass, field
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BeforeValidator, Field
from pydantic.dataclasses import dataclass as pydantic_dataclass
from tyro.conf import arg as tyro_arg

from vistrack.envs.maps import CORNER_WEDGE_DEG
from vistrack.envs.params import STRICT, Count, GameParams, Magnitude, PositiveCount, _real
from vistrack.envs.tracking import TrackingEnv
from vistrack.policies import starts as shared_starts
from vistrack.policies.corner import CornerSolution, solve
from vistrack.policies.corner_arena import plan_realisable
from vistrack.policies.corner_pursuer import exact_corner
from vistrack.policies.play import play
from vistrack.policies.registry import make

MAX_REDRAWS = 10_000
STARTS = ("finite", "env", "infinite", "class2")
RATIO_QUANTILES = (10, 25, 75, 90)


@pydantic_dataclass(frozen=True, config=STRICT)
class StressConfig:
    """One stress run (validated by pydantic; the game is a `GameParams`).

    Attributes:
        game: speeds, dt and radius (`vistrack.envs.params.GameParams`); its max_cycles is not
            used: each episode's horizon is `horizon_factor` * R_e / v_e.
        wedge_deg: obstacle angle theta_o in degrees, in (0, 180).
        speed_ratio: a = v_e / v_p > 0; when given it sets v_e = speed_ratio * v_p (default: the
            game's v_e / v_p).
        evader: evader policy (registry name or model path).
        episodes: number of seeded random starts.
        seed: first seed (episodes use seed, seed + 1, ...).
        horizon_factor: horizon in units of R_e / v_e (>= 1).
        starts: "finite", "env", "infinite" or "class2" (see the module docstring).
        pursuer: the pursuer under test; the guarantee is the analytic "corner" pursuer's, any
            other name measures how a baseline fares against the same bound T*.
        realisable_only: redraw starts whose optimal plan the arena cannot carry out (walls,
            agent radius); False keeps them, to measure that modelling difference.
    """

    game: Annotated[GameParams, tyro_arg(name="")] = GameParams()
    wedge_deg: Annotated[float, BeforeValidator(_real), Field(gt=0, lt=180, allow_inf_nan=False)] = CORNER_WEDGE_DEG
    speed_ratio: Magnitude | None = None
    evader: str = "tangent"
    episodes: PositiveCount = 500
    seed: Count = 0
    horizon_factor: Annotated[float, BeforeValidator(_real), Field(ge=1, allow_inf_nan=False)] = 2.0
    starts: Literal["finite", "env", "infinite", "class2"] = "finite"
    pursuer: str = "corner"
    realisable_only: bool = True

    @property
    def v_p(self) -> float:
        return self.game.v_p

    @property
    def v_e(self) -> float:
        return self.game.v_e if self.speed_ratio is None else self.speed_ratio * self.game.v_p

    @property
    def ratio(self) -> float:
        """v_e / v_p of this run."""
        return self.v_e / self.v_p

    @property
    def dt(self) -> float:
        return self.game.dt

    @property
    def radius(self) -> float:
        return self.game.radius

    def env_kwargs(self) -> dict[str, Any]:
        return {"map": "corner", "map_params": {"wedge_deg": self.wedge_deg}, "v_p": self.v_p,
                "v_e": self.v_e, "dt": self.dt, "radius": self.radius}


@dataclass(frozen=True)
class StressEpisode:
    """One start of a stress run (see the module docstring for the definitions)."""

    seed: int
    start: dict[str, tuple[float, float]]
    t_star: float
    strategy: str
    escape_time: float
    horizon_steps: int
    violation: bool
    early: bool
    unrealisable: int = 0
    """Draws redrawn as unrealisable before this start; with realisable_only=False, 1 when this
    start's own plan is unrealisable."""
    solver_errors: int = 0

    @property
    def ratio(self) -> float:
        return self.escape_time / self.t_star if math.isfinite(self.t_star) else math.nan


BATCH_CHUNK = 128
"""Starts drawn and played together on the batch (the progress bar moves once per chunk)."""


def run_stress(cfg: StressConfig, *, batch: bool = True) -> Iterator[StressEpisode]:
    """Play the corner pursuer against `cfg.evader` from `cfg.episodes` seeded starts, streamed
    (in seed order; on the batch a chunk of `BATCH_CHUNK` at a time: the same episodes)."""
    sampler = TrackingEnv(**cfg.env_kwargs())
    seeds = range(cfg.seed, cfg.seed + cfg.episodes)
    if batch and _batchable(cfg):
        for i in range(0, len(seeds), BATCH_CHUNK):
            chunk = [(seed, *draw_start(sampler, seed, cfg)) for seed in seeds[i:i + BATCH_CHUNK]]
            episodes = _play_chunk(cfg, chunk)
            if episodes is None:  # a vectorised pursuer without per-world solver-error counts
                seeds = seeds[i:]
                break
            yield from episodes
        else:
            return
    lineup = {"pursuer_0": make(cfg.pursuer, "pursuer_0"), "evader_0": make(cfg.evader, "evader_0")}
    for seed in seeds:
        start, sol, skipped, failed = draw_start(sampler, seed, cfg)
        steps = horizon_steps(cfg, start)
        errors = getattr(lineup["pursuer_0"], "solver_errors", 0)
        result = next(play(lineup, [seed], env_kwargs={**cfg.env_kwargs(), "max_cycles": steps},
                           starts={seed: start}))
        errors = getattr(lineup["pursuer_0"], "solver_errors", 0) - errors
        yield _episode(cfg, seed, start, sol, steps, result, skipped, errors + failed)


def horizon_steps(cfg: StressConfig, start: dict[str, tuple[float, float]]) -> int:
    """An episode's horizon in steps: `horizon_factor` * R_e / v_e, + 2 (module docstring)."""
    r_e = float(np.hypot(*np.array(start["evader_0"])))
    return math.ceil(cfg.horizon_factor * r_e / cfg.v_e / cfg.dt) + 2


def _episode(cfg: StressConfig, seed: int, start: dict[str, tuple[float, float]], sol: CornerSolution,
             steps: int, result: Any, skipped: int, errors: int) -> StressEpisode:
    escape = (result.steps + 1) * cfg.dt if result.winner == "evader" else math.inf
    t_star = float(sol.time)
    return StressEpisode(
        seed=seed, start=start, t_star=t_star, strategy=sol.strategy, escape_time=escape,
        horizon_steps=steps, violation=bool(escape < t_star - 2 * cfg.dt), early=bool(escape < t_star),
        unrealisable=skipped, solver_errors=errors)


def _batchable(cfg: StressConfig) -> bool:
    """Whether both policies' batched forms give their scalar actions exactly (a scalar loop does)."""
    from vistrack.policies.batch import make_batch

    return all(getattr(make_batch(name, agent), "matches_scalar", True)
               for name, agent in ((cfg.pursuer, "pursuer_0"), (cfg.evader, "evader_0")))


def _play_chunk(cfg: StressConfig, chunk: list[tuple[int, Any, CornerSolution, int, int]]) -> list[StressEpisode] | None:
    """The episodes of drawn starts (seed, start, solution, skipped, failed) as one batch; None if
    the pursuer's solver errors cannot be counted per world (then the caller plays them scalar)."""
    from vistrack.policies.batch import make_batch
    from vistrack.policies.play_batch import play_batch

    seeds = [c[0] for c in chunk]
    steps = [horizon_steps(cfg, c[1]) for c in chunk]
    forms = {"pursuer_0": make_batch(cfg.pursuer, "pursuer_0"), "evader_0": make_batch(cfg.evader, "evader_0")}
    results = play_batch(forms, seeds, env_kwargs=cfg.env_kwargs(), starts={c[0]: c[1] for c in chunk},
                         batched=True, max_cycles=steps)
    errors = _world_errors(forms["pursuer_0"], len(seeds))
    if errors is None:
        if hasattr(make(cfg.pursuer, "pursuer_0"), "solver_errors"):
            return None
        errors = [0] * len(seeds)
    return [_episode(cfg, seed, start, sol, n, res, skipped, err + failed)
            for (seed, start, sol, skipped, failed), n, res, err in zip(chunk, steps, results, errors, strict=True)]


def _world_errors(form: Any, b: int) -> list[int] | None:
    """Per world, the solver errors of a batched pursuer (its per-world `solver_errors` array, or
    its scalar copies' counts; None: it keeps none)."""
    from vistrack.policies.batch import ScalarLoop

    counts = getattr(form, "solver_errors", None)
    if isinstance(counts, np.ndarray) and counts.shape == (b,):
        return [int(c) for c in counts]
    if isinstance(form, ScalarLoop) and len(form.policies) == b:
        return [int(getattr(p, "solver_errors", 0)) for p in form.policies]
    return None


def draw_start(env: TrackingEnv, seed: int, cfg: StressConfig
               ) -> tuple[dict[str, tuple[float, float]], CornerSolution, int, int]:
    """Episode `seed`'s start, its corner solution, how many draws were skipped as unrealisable
    (with `realisable_only=False`: 1 if this start itself is unrealisable) and how many because
    the solver raised.

    See `starts` in the module docstring.
    """
    theta = math.radians(cfg.wedge_deg)
    tmap = env.map  # static: readable before the first reset()
    corner = exact_corner(tmap)
    assert corner is not None  # the stress test's map is the corner map
    count = {"unrealisable": 0, "failed": 0}
    found: dict[str, Any] = {}

    def accept(start: dict[str, tuple[float, float]]) -> bool:
        try:
            sol = solve(start["pursuer_0"], start["evader_0"], wedge_angle=theta, v_p=cfg.v_p, v_e=cfg.v_e)
        except RuntimeError as exc:  # the solver found no strategy (its bug): no T* to test against
            warnings.warn(f"stress: start of seed {seed} skipped: {exc}", RuntimeWarning, stacklevel=4)
            count["failed"] += 1
            return False
        if not _qualifies(sol, cfg.starts):
            return False
        ok = sol.strategy == "star" or plan_realisable(sol, corner, tmap, cfg.radius)
        if cfg.realisable_only and not ok:
            count["unrealisable"] += 1
            return False
        found.update(sol=sol, ok=ok)
        return True

    kind = {"finite": "start with finite T*", "infinite": "start with T* = inf outside S*",
            "class2": "class-2 start", "env": "start the solver can solve"}[cfg.starts]
    start = shared_starts.draw_start(env, seed, accept, MAX_REDRAWS,
                                     what=f"{kind} at wedge {cfg.wedge_deg} deg, speed ratio {cfg.ratio}"
                                          + ("" if cfg.starts == "env" else "; use starts='env'"))
    skipped = count["unrealisable"] if cfg.realisable_only else int(not found["ok"])
    return start, found["sol"], skipped, count["failed"]


def _qualifies(sol: CornerSolution, starts: str) -> bool:
    """Whether a start's solution is of the kind `starts` asks for (module docstring)."""
    if starts == "finite":
        return math.isfinite(sol.time)
    if starts == "infinite":
        return math.isinf(sol.time) and sol.strategy != "star"
    if starts == "class2":
        return sol.strategy == "class2"
    return True


def summarise(cfg: StressConfig, *, batch: bool = True) -> StressSummary:
    """Play the whole stress run of `cfg` (no progress display) and return its totals."""
    summary = StressSummary(cfg)
    for ep in run_stress(cfg, batch=batch):
        summary.add(ep)
    return summary


@dataclass
class StressSummary:
    """Running totals of a stress run; `to_dict()` is the report."""

    cfg: StressConfig
    episodes: int = 0
    violations: int = 0
    early: int = 0
    pursuer_wins: int = 0
    unrealisable: int = 0
    solver_errors: int = 0
    violation_seeds: list[int] = field(default_factory=list)
    _ratios: list[float] = field(default_factory=list)
    _ratio_seeds: list[int] = field(default_factory=list)

    def add(self, ep: StressEpisode) -> None:
        self.episodes += 1
        self.violations += ep.violation
        self.early += ep.early
        self.unrealisable += ep.unrealisable
        self.solver_errors += ep.solver_errors
        self.pursuer_wins += not math.isfinite(ep.escape_time)
        if ep.violation:
            self.violation_seeds.append(ep.seed)
        if math.isfinite(ep.t_star):
            self._ratios.append(ep.ratio)
            self._ratio_seeds.append(ep.seed)

    @property
    def ratios(self) -> list[float]:
        """Escape time / T* of every finite-T* start, in play order (inf: no escape)."""
        return list(self._ratios)

    def to_dict(self) -> dict[str, Any]:
        r = np.array(self._ratios)
        worst = int(np.argmin(r)) if len(r) else None

        def num(x: float | None) -> float | None:
            return None if x is None or not math.isfinite(x) else round(float(x), 6)

        quantiles = {f"ratio_p{q}": num(float(np.percentile(r, q, method="inverted_cdf"))) if len(r) else None
                     for q in RATIO_QUANTILES}  # inverted_cdf: a sample value, no inf - inf
        return {
            "episodes": self.episodes,
            "violations": self.violations,
            "min_ratio": num(float(r.min())) if len(r) else None,
            "median_ratio": num(float(np.median(r))) if len(r) else None,
            **quantiles,
            "escaped_within_1.1": round(float(np.mean(r <= 1.1)), 6) if len(r) else None,
            "pursuer_wins": self.pursuer_wins,
            "evader_wins": self.episodes - self.pursuer_wins,
            "early": self.early,
            "unrealisable": self.unrealisable,
            "solver_errors": self.solver_errors,
            "finite_t_star": len(r),
            "violation_seeds": self.violation_seeds[:50],
            "worst_seed": None if worst is None else self._ratio_seeds[worst],
            **{k: v for k, v in asdict(self.cfg).items() if k != "game"},
            **self.cfg.game.as_dict(), "v_e": self.cfg.v_e, "speed_ratio": self.cfg.ratio,
        }
