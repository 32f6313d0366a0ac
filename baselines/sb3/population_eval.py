"""Matchups of a population run on held-out paired starts, streamed to ``matchups.jsonl``.

Every matchup (one pursuer, one evader) plays the same episodes: seeds
`vistrack.baselines.sb3.population_config.eval_seeds` (4,000,000 on, never a training seed) from
the starts `vistrack.policies.starts.sample_starts` draws for them, so any two matchups are a
paired comparison. Episodes are played as one batch of worlds (`vistrack.policies.play_batch`):
learned policies through one forward pass per step (their actions equal the scalar policy's to
float32 roundoff, so a row may differ from the scalar `play()` in the last bits; the scripted and
analytic ones exactly), policies without a vectorised form in the scalar loop.

``matchups.jsonl`` holds one JSON object per finished matchup: {"pursuer", "evader" (display
names), "seeds" (first, count), "times" (tracking time per episode, s), "escaped" (per episode)}.
A matchup in the file is never played again; a line of other seeds is refused (another run).
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from vistrack.baselines.evaluation.stats import mean_ci, wilson
from vistrack.envs.errors import InputError

MATCHUPS_FILE = "matchups.jsonl"


def display_name(spec: str) -> str:
    """A policy's name in tables: the registry name, or a model path's stem."""
    return Path(spec).stem if spec.endswith(".zip") else spec


@dataclass(frozen=True)
class MatchupStats:
    """One matchup's statistics over the held-out episodes (95% intervals)."""

    pursuer: str
    evader: str
    episodes: int
    tracking_time: float
    tracking_time_ci: tuple[float, float]
    escape_rate: float
    escape_rate_ci: tuple[float, float]

    def to_dict(self) -> dict[str, Any]:
        return {"pursuer": self.pursuer, "evader": self.evader, "episodes": self.episodes,
                "tracking_time": self.tracking_time, "tracking_time_ci": list(self.tracking_time_ci),
                "escape_rate": self.escape_rate, "escape_rate_ci": list(self.escape_rate_ci)}


def stats_of(row: Mapping[str, Any]) -> MatchupStats:
    """`MatchupStats` of one ``matchups.jsonl`` row (Student-t interval of the mean, Wilson of the rate)."""
    times = [float(t) for t in row["times"]]
    m, lo, hi = mean_ci(times)
    escapes = sum(bool(e) for e in row["escaped"])
    return MatchupStats(row["pursuer"], row["evader"], len(times), m, (lo, hi), escapes / max(1, len(times)),
                        wilson(escapes, len(times)))


class MatchupStore:
    """The finished matchups of a run folder (``matchups.jsonl``), appended one line at a time."""

    def __init__(self, out: Path, seeds: Sequence[int]) -> None:
        self.path = out / MATCHUPS_FILE
        self.seeds = [int(seeds[0]), len(seeds)]
        self.rows: dict[tuple[str, str], dict[str, Any]] = {}
        if self.path.is_file():
            for n, line in enumerate(self.path.read_text().splitlines(), 1):
                if not line.strip():
                    continue
                try:
                    row = json.loads(line)
                except json.JSONDecodeError:
                    if n == len(self.path.read_text().splitlines()):
                        continue  # the last line of an interrupted write: played again
                    raise InputError(f"{self.path}: line {n} is not JSON") from None
                if row.get("seeds") != self.seeds:
                    raise InputError(f"{self.path}: line {n} was played on seeds {row.get('seeds')}, this run's "
                                     f"are {self.seeds} (another --episodes?)")
                self.rows[(row["pursuer"], row["evader"])] = row

    def has(self, pursuer: str, evader: str) -> bool:
        return (display_name(pursuer), display_name(evader)) in self.rows

    def add(self, pursuer: str, evader: str, times: Iterable[float], escaped: Iterable[bool]) -> None:
        key = (display_name(pursuer), display_name(evader))
        row: dict[str, Any] = {"pursuer": key[0], "evader": key[1], "seeds": self.seeds,
               "times": [round(float(t), 6) for t in times], "escaped": [bool(e) for e in escaped]}
        with self.path.open("a") as f:
            f.write(json.dumps(row) + "\n")
            f.flush()
        self.rows[key] = row

    def stats(self, pursuer: str, evader: str) -> MatchupStats:
        return stats_of(self.rows[(display_name(pursuer), display_name(evader))])


def play_matchup(pursuer: str, evader: str, live: Mapping[str, Any], seeds: Sequence[int],
                 starts: Mapping[int, Any]) -> tuple[list[float], list[bool]]:
    """Tracking times and escapes of `pursuer` against `evader` from the paired starts, one batch."""
    from vistrack.policies.play_batch import play_batch

    results = play_batch({"pursuer_0": pursuer, "evader_0": evader}, seeds, env_kwargs=dict(live), starts=starts)
    return [float(r.tracking_time) for r in results], [r.winner == "evader" for r in results]


def prefix_rows(out: Path, seeds: Sequence[int]) -> dict[tuple[str, str], dict[str, Any]]:
    """The matchups of ``out/matchups.jsonl`` played on a prefix of `seeds` (the same first seed,
    fewer episodes), by (pursuer, evader): each episode depends on its own seed only (its start,
    both policies' seeds), so a matchup played on `seeds` may keep those episodes and play the rest.

    Raises:
        InputError: no ``matchups.jsonl`` in `out`, a line that is not JSON, or one on other seeds.
    """
    path = out / MATCHUPS_FILE
    if not path.is_file():
        raise InputError(f"{path}: no such file (not a population run folder)")
    rows: dict[tuple[str, str], dict[str, Any]] = {}
    for n, line in enumerate(path.read_text().splitlines(), 1):
        if not line.strip():
            continue
        try:
            row = json.loads(line)
        except json.JSONDecodeError:
            raise InputError(f"{path}: line {n} is not JSON") from None
        first, count = row.get("seeds", [None, None])
        if first != int(seeds[0]) or not isinstance(count, int) or not 0 < count <= len(seeds):
            raise InputError(f"{path}: line {n} was played on seeds {row.get('seeds')}, not on a prefix of "
                             f"{int(seeds[0])}..{int(seeds[-1])}")
        rows[(row["pursuer"], row["evader"])] = row
    return rows


def play_extending(pursuer: str, evader: str, live: Mapping[str, Any], seeds: Sequence[int],
                   starts: Mapping[int, Any], prefix: Mapping[str, Any] | None = None) -> tuple[list[float], list[bool]]:
    """`play_matchup` on `seeds`, keeping the episodes of `prefix` (a `prefix_rows` row, the first
    of `seeds`) and playing only the others."""
    if prefix is None:
        return play_matchup(pursuer, evader, live, seeds, starts)
    n = len(prefix["times"])
    times, escaped = [float(t) for t in prefix["times"]], [bool(e) for e in prefix["escaped"]]
    if n < len(seeds):
        rest = list(seeds[n:])
        more_t, more_e = play_matchup(pursuer, evader, live, rest, {s: starts[s] for s in rest})
        times, escaped = times + more_t, escaped + more_e
    return times, escaped


def play_missing(store: MatchupStore, pairs: Sequence[tuple[str, str]], live: Mapping[str, Any],
                 seeds: Sequence[int], starts: Mapping[int, Any], *, progress: bool = True,
                 desc: str = "evaluate") -> int:
    """Play every (pursuer, evader) of `pairs` not in `store` yet; returns how many were played."""
    from tqdm import tqdm

    todo = [(p, e) for p, e in dict.fromkeys(pairs) if not store.has(p, e)]
    for p, e in tqdm(todo, desc=desc, unit="matchup", disable=not progress or not todo, dynamic_ncols=True):
        times, escaped = play_matchup(p, e, live, seeds, starts)
        store.add(p, e, times, escaped)
    return len(todo)


def worst_case(store: MatchupStore, pursuer: str, evaders: Sequence[str]) -> tuple[MatchupStats, list[MatchupStats]]:
    """The pursuer's worst matchup over `evaders` (least mean tracking time) and all of them."""
    rows = [store.stats(pursuer, e) for e in evaders]
    return min(rows, key=lambda s: (s.tracking_time, -s.escape_rate)), rows


def worst_case_gap(mine: Mapping[str, Sequence[float]], other: Mapping[str, Sequence[float]], *,
                   resamples: int = 2000, seed: int = 0) -> tuple[float, float, float]:
    """The difference of two pursuers' worst cases (least mean tracking time over their evaders),
    `mine` minus `other`, with a 95% paired bootstrap interval: every resample draws the episodes
    (the paired starts) with replacement, the same draw for every matchup, and takes each pursuer's
    least mean anew (so the choice of the worst evader is redone in every resample).

    Args:
        mine, other: evader -> tracking time per episode, all on the same starts in the same order.
        resamples: bootstrap resamples.
        seed: the resampling's seed.

    Returns:
        (gap of the means, 2.5th percentile, 97.5th percentile), in seconds.
    """
    import numpy as np

    a = np.array([list(t) for t in mine.values()], dtype=float)
    b = np.array([list(t) for t in other.values()], dtype=float)
    if a.ndim != 2 or b.ndim != 2 or a.shape[1] != b.shape[1] or a.shape[1] == 0:
        raise ValueError(f"worst_case_gap: matchups of {a.shape} and {b.shape} episodes are not paired")
    n = a.shape[1]
    rng = np.random.default_rng(seed)
    gaps = np.empty(resamples)
    for k in range(resamples):
        idx = rng.integers(0, n, n)
        gaps[k] = a[:, idx].mean(axis=1).min() - b[:, idx].mean(axis=1).min()
    lo, hi = np.percentile(gaps, [2.5, 97.5])
    return float(a.mean(axis=1).min() - b.mean(axis=1).min()), float(lo), float(hi)


def best_case(store: MatchupStore, evader: str, pursuers: Sequence[str]) -> MatchupStats:
    """The evader's best matchup over `pursuers` (least mean tracking time)."""
    return min((store.stats(p, evader) for p in pursuers), key=lambda s: (s.tracking_time, -s.escape_rate))
