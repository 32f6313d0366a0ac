"""`play_batch`: the episodes of one line-up, one per seed, played as one batch of worlds.

The same episodes as `vistrack.policies.play.play` (its doc page has the episode protocol and the
time bookkeeping): world i of a `BatchTrackingEnv` (``autoreset=False``) is the scalar env reset
with seed ``seeds[i]`` (and placed at ``starts[seeds[i]]``), every policy is its batched form
(`vistrack.policies.make_batch`) reset with the same seeds, and a world freezes at its episode's
end while the others play on. So the `EpisodeResult` of every seed equals the scalar loop's
(``tests/policies/test_play_batch.py`` checks it row for row), provided each batched policy gives
exactly its scalar policy's actions: `exact_batch` says which do (the vectorised forms of the
registered scripted and analytic policies, and learned policies whose scalar and batched forms
act through one batch-size-independent kernel, ``vistrack.baselines.sb3.exact_forward``; not the
scalar-loop fallback, which is exact but gains nothing, nor a form that says
``matches_scalar = False``, e.g. a learned model whose network that kernel does not support).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from vistrack.policies.base import Policy
from vistrack.policies.play import EpisodeResult, Start


def exact_batch(policy: Any) -> bool:
    """Whether a batched policy is vectorised and gives its scalar policy's actions bit for bit.

    Every vectorised form of `make_batch` does (its tests check batched == scalar exactly) unless
    it says ``matches_scalar = False`` (learned models outside `exact_forward`'s support).
    """
    return bool(getattr(policy, "vectorised", False)) and bool(getattr(policy, "matches_scalar", True))


def batch_lineup(lineup: Mapping[str, str | Policy]) -> dict[str, Any] | None:
    """The batched forms of a line-up, or None if any of them is not `exact_batch`."""
    from vistrack.policies import make_batch

    out = {}
    for agent, spec in lineup.items():
        policy = make_batch(spec, agent)
        if not exact_batch(policy):
            return None
        out[agent] = policy
    return out


def play_batch(lineup: Mapping[str, str | Policy] | Mapping[str, Any], seeds: Sequence[int], *,
               env_kwargs: Mapping[str, Any] | None = None,
               starts: Mapping[int, Start] | None = None, batched: bool = False,
               max_cycles: Sequence[int] | None = None,
               recordings: list[Recording] | None = None) -> list[EpisodeResult]:
    """One episode per seed, all at once; the results in the order of `seeds`.

    Args:
        lineup: agent id -> registry name, model path or Policy (made batched here), or, with
            `batched`, agent id -> batched policy (from `batch_lineup`).
        seeds: episode seeds (distinct or not: each is its own world).
        env_kwargs: `TrackingEnv` keyword arguments.
        starts: seed -> start positions {agent id or role: (x, y)}; seeds not in it start where
            the env samples them.
        batched: `lineup` already holds batched policies.
        max_cycles: each episode's own horizon in steps (one per seed, as `play` with
            ``env_kwargs["max_cycles"]`` = that number; the batch env's per-world horizon); None:
            ``env_kwargs``' one for all.
        recordings: if a list, one `Recording` per seed is appended to it (in the order of
            `seeds`): every agent's positions after 0, 1, ... steps up to the episode's end and
            whether each pursuer saw the evader then (what an episode GIF draws).

    Raises:
        ValueError: bad line-up, seeds or starts (as `play`).
    """
    from vistrack.envs.batch import BatchTrackingEnv
    from vistrack.envs.infos import WINNER_EVADER, WINNER_NAMES, WINNER_NONE
    from vistrack.policies import make_batch

    seeds = [int(s) for s in seeds]
    if not seeds:
        return []
    env = BatchTrackingEnv(len(seeds), autoreset=False, **dict(env_kwargs or {}))
    agents = env.possible_agents
    if sorted(lineup) != sorted(agents):
        raise ValueError(f"line-up must name exactly the env's agents {agents}; got {sorted(lineup)}")
    policies = dict(lineup) if batched else {a: make_batch(lineup[a], a) for a in agents}
    if max_cycles is not None and len(max_cycles) != len(seeds):
        raise ValueError(f"max_cycles must have one horizon per seed ({len(seeds)}), got {len(max_cycles)}")
    obs, _ = env.reset(seed=seeds, options=None if max_cycles is None else
                       {"max_cycles": np.asarray([int(m) for m in max_cycles], dtype=np.int64)})
    _place(env, seeds, starts)
    obs = _observe(env)
    for policy in policies.values():
        policy.reset(seed=seeds)
    state = env.world_state()
    first = state.positions.copy()
    b = len(seeds)
    winner = np.zeros(b, dtype=np.int8)
    broke = np.full((b, 2), np.nan)
    record = recordings is not None
    track, seen = [first.copy()] if record else [], [_seen(state)] if record else []
    while not env.done.all():
        actions = {a: policies[a].act(obs[a], state) for a in agents}
        obs, _, _, _, infos = env.step(actions)
        info = infos[agents[0]]
        new = (winner == WINNER_NONE) & (info["winner"] != WINNER_NONE)
        winner[new] = info["winner"][new]
        broke[new] = info["broke_at"][new]
        state = env.world_state()
        if record:
            track.append(state.positions.copy())
            seen.append(_seen(state))
    if recordings is not None:
        pos, vis = np.stack(track), np.stack(seen)  # (T + 1, B, A, 2), (T + 1, B, P)
        for i in range(b):
            n = int(state.step[i])
            recordings.append(Recording(pos[:n + 1, i].copy(), vis[:n + 1, i].copy()))
    out = []
    for i, seed in enumerate(seeds):
        evader_won = winner[i] == WINNER_EVADER
        steps = int(state.step[i]) - (1 if evader_won else 0)
        start = {a: (float(first[i, k, 0]), float(first[i, k, 1])) for k, a in enumerate(agents)}
        out.append(EpisodeResult(seed, steps, steps * float(state.dt), WINNER_NAMES[int(winner[i])],
                                 (float(broke[i, 0]), float(broke[i, 1])) if evader_won else None, start))
    return out


@dataclass(frozen=True)
class Recording:
    """One batched episode as played: `positions` (n + 1, agents, 2) after 0, 1, ..., n steps (n: the
    steps the env ran, the last one where the episode ended) and `seen` (n + 1, pursuers) whether
    each pursuer saw the evader then (`vistrack.baselines.figures.episode_gif.Replay`'s arrays)."""

    positions: np.ndarray
    seen: np.ndarray


def _seen(state: Any) -> np.ndarray:
    """(B, P): pursuer p sees the (first) evader in world i."""
    return state.los[:, state.pursuers, int(state.evaders[0])].copy()


def _place(env: Any, seeds: list[int], starts: Mapping[int, Start] | None) -> None:
    """Place the worlds whose seed has a start (grouped by the agents the starts name)."""
    if not starts:
        return
    groups: dict[tuple[str, ...], list[int]] = {}
    for i, s in enumerate(seeds):
        if s in starts and starts[s]:
            groups.setdefault(tuple(sorted(starts[s])), []).append(i)
    for keys, rows in groups.items():
        mask = np.zeros(len(seeds), dtype=bool)
        mask[rows] = True
        placed = {}
        for key in keys:
            arr = np.zeros((len(seeds), 2))
            for i in rows:
                arr[i] = [float(v) for v in starts[seeds[i]][key]]
            placed[key] = arr
        env.reset(options={"reset_mask": mask, **placed})


def _observe(env: Any) -> dict[str, np.ndarray]:
    """Every agent's observation now (a reset with an all-False mask changes nothing)."""
    obs, _ = env.reset(options={"reset_mask": np.zeros(env.num_envs, dtype=bool)})
    return obs
