"""Evaluate a policy against opponents with `play()`, with confidence intervals.

Used by training (periodic evaluation, the sidecar's score) and the learned-policy report.
Every opponent is played from the same seeded starts (`sample_starts`), so scores of
different opponents and of different training steps are paired comparisons.

Scores are from the learner's side: `win_rate` is the fraction of episodes the learner's
role wins (an evader wins when line of sight breaks, a pursuer when it holds until the
step limit), `tracking_time` the mean time LOS held in s. Intervals are 95%: Wilson for
rates, Student-t for means.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from vistrack.baselines.evaluation.stats import mean_ci, wilson
from vistrack.policies.base import Policy
from vistrack.policies.play import play
from vistrack.policies.play_batch import batch_lineup, play_batch
from vistrack.policies.registry import role_of
from vistrack.policies.starts import sample_starts


@dataclass(frozen=True)
class Score:
    """One policy against one opponent over a seed list."""

    opponent: str
    episodes: int
    wins: int
    win_rate: float
    win_rate_ci: tuple[float, float]
    tracking_time: float
    tracking_time_ci: tuple[float, float]

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def opponent_agent(agent: str) -> str:
    """The id of the single opponent of `agent` ("evader_0" <-> "pursuer_0")."""
    return "pursuer_0" if role_of(agent) == "evader" else "evader_0"


def eval_seeds(episodes: int, base: int = 1_000_000) -> list[int]:
    """Evaluation seeds, disjoint from training seeds (which start at the run's seed)."""
    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    return list(range(base, base + episodes))


def score_results(opponent: str, winners: Iterable[str], times: Iterable[float], role: str) -> Score:
    """A `Score` from per-episode winners and tracking times."""
    winners, times = list(winners), [float(t) for t in times]
    wins = sum(w == role for w in winners)
    m, lo, hi = mean_ci(times)
    return Score(opponent, len(winners), wins, wins / max(1, len(winners)), wilson(wins, len(winners)),
                 m, (lo, hi))


def _vectorised_lineup(lineup: Mapping[str, Any]) -> dict[str, Any] | None:
    """The batched forms of a line-up if every one is vectorised (learned ones included), else None."""
    from vistrack.policies import make_batch

    out = {agent: make_batch(spec, agent) for agent, spec in lineup.items()}
    return out if all(bool(getattr(p, "vectorised", False)) for p in out.values()) else None


def evaluate(policy: Policy, opponents: Sequence[str], env_kwargs: Mapping[str, Any], seeds: Sequence[int],
             starts: Mapping[int, Mapping[str, tuple[float, float]]] | None = None, *,
             learned_batch: bool = False) -> dict[str, Any]:
    """Play `policy` against every opponent from the same starts.

    Args:
        policy: the learner (its `agent` decides its role).
        opponents: opponent policy names or model paths.
        env_kwargs: `TrackingEnv` arguments.
        seeds: episode seeds.
        starts: seed -> start positions (default: `sample_starts(env_kwargs, seeds)`).
        learned_batch: also play line-ups with learned policies as one batch when every policy
            has a vectorised form. A learned policy's batched forward pass may differ from its
            scalar one in the last float32 bit, which can change an episode, so tournaments,
            reports and final scores leave it off; training curves use it (10x faster).

    Returns:
        {"win_rate": mean over opponents, "tracking_time": mean over opponents,
        "episodes": per opponent, "opponents": {name: Score.to_dict()}}.
    """
    if not opponents:
        raise ValueError("evaluate needs at least one opponent")
    role = role_of(policy.agent)
    # every agent of the other side plays the opponent (a team of pursuers, several evaders)
    count = int(env_kwargs.get("n_evaders" if role == "pursuer" else "n_pursuers", 1))
    others = [f"{opponent_agent(policy.agent).rsplit('_', 1)[0]}_{k}" for k in range(count)]
    starts = sample_starts(env_kwargs, seeds) if starts is None else starts
    per: dict[str, Score] = {}
    for name in opponents:
        lineup: dict[str, Any] = {policy.agent: policy, **dict.fromkeys(others, name)}
        batch = batch_lineup(lineup) or (_vectorised_lineup(lineup) if learned_batch else None)
        results = play_batch(batch, seeds, env_kwargs=env_kwargs, starts=starts, batched=True) if batch else \
            list(play(lineup, seeds, env_kwargs=env_kwargs, starts=starts))
        per[name] = score_results(name, (r.winner for r in results), (r.tracking_time for r in results), role)
    return {"win_rate": float(np.mean([s.win_rate for s in per.values()])),
            "tracking_time": float(np.mean([s.tracking_time for s in per.values()])),
            "episodes": len(seeds),
            "opponents": {k: s.to_dict() for k, s in per.items()}}
