"""Runs a tournament: plan the missing episodes, play them on local workers, stream rows.

Every matchup on a map plays the same seeds from the same start positions
(`vistrack.policies.play.sample_starts`, drawn once per map in the main process; on a
corner map with starts="finite", per seed the first of its deterministic redraws whose
T* is finite, `finite_starts`), so matchups are paired comparisons. The work is split into tasks of a few seeds of one
matchup on one map; each task builds its own env and fresh policies inside the worker
(`play()` does), so a result depends only on (matchup, map, seed), never on which
worker ran it or in which order: a resumed run reproduces an uninterrupted one row for
row. Workers are processes of the "forkserver" start method where the platform has it,
else "spawn" (never "fork", unsafe in a process that may hold threads, e.g. torch's); one worker runs
in-process. Each finished task's rows are written and flushed at once by the main
process, which alone owns the results file.

Row fields (one JSON object per episode): config_hash, pursuer, evader, map, seed,
start {agent: [x, y]}, steps, tracking_time (s), winner ("evader" | "pursuer"),
broke_at ([x, y] | null), and on corner maps t_star (s; the string "inf" when the
pursuer can track forever) and ratio = tracking_time / min(T*, horizon); both null on
other maps.
"""

from __future__ import annotations

import math
import os
import random
import sys
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from vistrack.baselines.tournament import recordings
from vistrack.baselines.tournament.store import Key, ResultsStore
from vistrack.baselines.tournament.telling import ratio
from vistrack.baselines.tournament.tournament_config import TournamentConfig, TournamentMap
from vistrack.baselines.tournament.workers import RECORDING, Done, Starts, Task, execute_local
from vistrack.envs.errors import InputError, check_out_dir
from vistrack.envs.maps import load_map


@dataclass(frozen=True)
class MapRun:
    """One map made ready: its built map, env kwargs, start positions and T* per seed."""

    spec: TournamentMap
    env_kwargs: dict[str, Any]
    starts: Starts
    t_star: dict[int, float] | None  # None off corner maps


def map_env_kwargs(cfg: TournamentConfig, spec: TournamentMap) -> dict[str, Any]:
    """TrackingEnv kwargs of one map of the tournament (the built map object included)."""
    return {**cfg.env_kwargs(), "map": load_map(spec.source, **spec.params),
            **({"n_pursuers": spec.n_pursuers, "n_evaders": spec.n_evaders} if spec.team else {})}


def prepare_map(cfg: TournamentConfig, spec: TournamentMap) -> MapRun:
    """Build a map, draw the shared start positions of every seed and solve T* on corner maps."""
    from vistrack.policies.starts import corner_game, corner_t_star, finite_starts, sample_starts

    env_kwargs = map_env_kwargs(cfg, spec)
    corner = corner_game(env_kwargs["map"])
    if corner is None or spec.team:  # T* is the one-on-one corner game's
        return MapRun(spec, env_kwargs, sample_starts(env_kwargs, cfg.seeds), None)
    if spec.starts == "finite":
        starts, times = finite_starts(env_kwargs, cfg.seeds, corner, cfg.v_p, cfg.v_e)
    else:
        starts = sample_starts(env_kwargs, cfg.seeds)
        times = {s: corner_t_star(st, corner, cfg.v_p, cfg.v_e) for s, st in starts.items()}
    return MapRun(spec, env_kwargs, starts, times)


def add_t_star(row: dict[str, Any], run: MapRun, horizon: float) -> dict[str, Any]:
    """Row + t_star and ratio (see the module docstring)."""
    if run.t_star is None:
        return {**row, "t_star": None, "ratio": None}
    t = run.t_star[int(row["seed"])]
    return {**row, "t_star": "inf" if math.isinf(t) else t, "ratio": ratio(row["tracking_time"], t, horizon)}


def preflight(cfg: TournamentConfig, runs: Iterable[MapRun], needed: set[tuple[str, str, str]]) -> list[str]:
    """Build every needed (policy, map) pair and let it act once, before any episode runs.

    Returns:
        Warnings: learned policies (those with a sidecar `meta`) trained at another dt, other
        speeds or another agent radius than the tournament plays (they still play).

    Raises:
        InputError: a policy that cannot be built (e.g. a model file that is not a saved model:
            the loader's error, naming the file), or one that cannot play a map (naming the
            policy and the map, with the hint to restrict it to some maps).
    """
    from vistrack.envs.tracking import TrackingEnv
    from vistrack.policies import registry

    warnings: dict[str, str] = {}
    for run in runs:
        wanted = sorted({(agent, name) for (label, agent, name) in needed if label == run.spec.label})
        if not wanted:
            continue
        env = TrackingEnv(**run.env_kwargs)
        seed = cfg.seeds[0]
        obs, _ = env.reset(seed=seed, options=run.starts[seed])
        state = env.world_state()
        for agent, name in wanted:
            policy = registry.make(name, agent)  # a bad model file: its loader's error as it is
            try:
                policy.reset(seed)
                policy.act(obs[agent], state)
            except (ValueError, NotImplementedError) as exc:  # the policy refuses this map
                raise InputError(
                    f"{agent.split('_')[0]} policy {name!r} cannot play map {run.spec.label!r}: {exc} "
                    f"(restrict it to some maps in the config: {{name = {name!r}, maps = [...]}})") from None
            meta = getattr(policy, "meta", None) or {}
            trained = {k: meta.get(k, meta.get("env_kwargs", {}).get(k)) for k in ("dt", "v_p", "v_e", "radius")}
            played = {"dt": cfg.dt, "v_p": cfg.v_p, "v_e": cfg.v_e, "radius": cfg.radius}
            diff = [f"{k} {trained[k]:g} (here {played[k]:g})" for k in played
                    if isinstance(trained[k], int | float) and not math.isclose(trained[k], played[k])]
            if diff:
                warnings[name] = f"learned policy {name!r} was trained at {', '.join(diff)}"
        env.close()
    return sorted(warnings.values())


BATCH_CHUNK = 256
"""Most seeds of one matchup in one batch task (a batch of that many worlds)."""
KEEP_TELLING = 3
"""Telling episodes a batch task records for the report's GIFs (the evader's best, the median, the
pursuer's best: every GIF the default report draws; others are replayed)."""


def plan(cfg: TournamentConfig, runs: dict[str, MapRun], done: Callable[[Key], bool], *,
         workers: int, batch: bool = True) -> list[Task]:
    """Tasks for every episode not yet done, shuffled (fixed seed) for an even ETA.

    With `batch`, a matchup whose policies all have an exact vectorised batched form
    (`vistrack.policies.play_batch.exact_batch`) plays its seeds as batch tasks (the same rows).
    """
    todo = [(m.label, p, e) for m in cfg.maps for p, e in cfg.matchups(m)]
    missing = {k: [s for s in cfg.seeds if not done((k[1], k[2], k[0], s))] for k in todo}
    total = sum(map(len, missing.values()))
    sources = cfg.sources()
    chunk = max(1, min(8, math.ceil(total / max(1, 4 * workers))))
    exact: dict[tuple[str, str], bool] = {}
    tasks = []
    for (label, p, e), seeds in missing.items():
        run = runs[label]
        lineup = run.spec.lineup(sources[("pursuer", p)], sources[("evader", e)])
        batched = batch and not run.spec.team and all(_exact(exact, agent, name) for agent, name in lineup.items())
        size = BATCH_CHUNK if batched else chunk
        for i in range(0, len(seeds), size):
            part = tuple(seeds[i:i + size])
            tasks.append(Task(label, p, e, part, run.env_kwargs, {s: run.starts[s] for s in part}, lineup,
                              batched, KEEP_TELLING if batched else 0,
                              None if run.t_star is None else {s: run.t_star[s] for s in part}, cfg.horizon))
    random.Random(0).shuffle(tasks)
    return tasks


def _exact(cache: dict[tuple[str, str], bool], agent: str, name: str) -> bool:
    """Whether policy `name` for `agent` has an exact vectorised batched form (`exact_batch`)."""
    key = (agent, name)
    if key not in cache:
        from vistrack.policies import make_batch
        from vistrack.policies.play_batch import exact_batch

        cache[key] = exact_batch(make_batch(name, agent))
    return cache[key]


@dataclass(frozen=True)
class RunSummary:
    """What a call to `run_tournament` did."""

    out: Path
    total: int
    resumed: int
    played: int
    wall_s: float = 0.0
    cpu_s: float = 0.0  # CPU seconds the episodes took in their (worker) processes


def run_tournament(cfg: TournamentConfig, out: str | os.PathLike[str], *, workers: int | None = None,
                   backend: str = "local", progress: bool = True,
                   on_row: Callable[[dict[str, Any]], None] | None = None, batch: bool = True,
                   fresh: bool = False) -> RunSummary:
    """Play every missing episode of `cfg` into `out`/results.jsonl.

    Args:
        cfg: a validated config.
        out: output folder; results already there (of the same config hash) are kept.
        workers: worker count (default: the config's, 0 = every core).
        backend: "local" (process pool) or "ray" (vistrack.baselines.tournament.ray_backend).
        progress: show a tqdm bar with ETA on stderr.
        on_row: called with each row after it is written (tests use it to interrupt a run).
        batch: play the matchups whose policies all have exact batched forms as batches (the
            same rows as the scalar path; False plays every episode in the scalar env).
        fresh: discard the results already in `out` first (under the folder's lock).

    Raises:
        InputError: `out` held by another run or holding results of another config, a policy
            that cannot play a map.
    """
    from tqdm import tqdm

    if backend not in ("local", "ray"):
        raise InputError(f"backend must be 'local' or 'ray', got {backend!r}")
    n_workers = workers if workers is not None and workers > 0 else cfg.n_workers()
    t0 = time.perf_counter()
    store = ResultsStore(check_out_dir(out), cfg.hash, cfg.identity(), fresh=fresh)
    if fresh:
        recordings.clear(out)
    try:
        runs = {m.label: prepare_map(cfg, m) for m in cfg.maps}
        total = sum(len(cfg.matchups(m)) for m in cfg.maps) * len(cfg.seeds)
        resumed = len(store)
        tasks = plan(cfg, runs, store.__contains__, workers=n_workers, batch=batch)
        needed = {(t.map_label, a, n) for t in tasks for a, n in t.lineup.items()}
        for warning in preflight(cfg, runs.values(), needed):
            print(f"warning: {warning}", file=sys.stderr)
        if backend == "ray":
            from vistrack.baselines.tournament.ray_backend import execute_ray

            results: Iterator[Done] = execute_ray(tasks)
        else:
            results = execute_local(tasks, n_workers)
        played, cpu = 0, 0.0
        with tqdm(total=total, initial=resumed, desc="tournament", unit="ep", file=sys.stderr,
                  disable=not progress, dynamic_ncols=True) as bar:
            for rows, cpu_s in results:
                cpu += cpu_s
                for row in rows:
                    recorded = row.pop(RECORDING, None)
                    row = add_t_star(row, runs[row["map"]], cfg.horizon)
                    bar.update(1)
                    if not store.append(row):
                        continue  # another run wrote it first (it keeps its recording too)
                    if recorded is not None:
                        recordings.save(out, cfg.hash, row, *recorded)
                    played += 1
                    if on_row is not None:
                        on_row(row)
        resumed = len(store) - played  # with the rows another run wrote while this one played
    finally:
        store.close()
    return RunSummary(Path(out), total, resumed, played, time.perf_counter() - t0, cpu)
