"""Run line-ups of policies in the tracking env: one seeded episode per seed, streamed.

`play` is the single episode loop shared by the stress test, training evaluation and the
tournament. A line-up maps agent ids ("pursuer_0", "evader_0") to registry names, model
paths (``*.zip``, resolved by `vistrack.policies.registry.make`) or ready `Policy` objects.

Episode protocol (one per seed):

1. every policy is reset with the episode seed;
2. ``env.reset(seed=seed, options=starts[seed])`` (options only when `starts` has the seed);
3. each step every policy gets ``policy.act(obs[agent], env.world_state())`` (the same
   snapshot for all agents of that step) and the env steps all actions at once;
4. the episode ends when the env's ``info["winner"]`` code is set: `WINNER_EVADER` (LOS broke,
   a termination; ``info["broke_at"]`` is where) or `WINNER_PURSUER` (the step limit, a
   truncation); a termination wins over a truncation of the same step (see
   `vistrack.envs.tracking`, "Infos").

Time bookkeeping: `tracking_time = steps * dt`, where `steps` counts the steps after which
LOS still held; the step at which LOS broke is not counted. So an evader first hidden at
time k * dt yields tracking_time (k - 1) * dt.

With several evaders (``n_evaders > 1``) the episode runs until every evader has escaped or
the step limit; each evader's own tracked time is in `EpisodeResult.evader_times`,
`tracking_time` is their mean (the mean tracked time per evader), `steps` counts the steps
after which at least one evader was still tracked, `winner` is the team's ("evader" only when
all escaped) and `broke_at` is where the first one escaped.

Start positions shared by several line-ups (paired comparisons) come from
`vistrack.policies.starts`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from vistrack.envs.errors import InputError
from vistrack.policies.base import Policy
from vistrack.policies.registry import make

Start = Mapping[str, tuple[float, float]]


@dataclass(frozen=True)
class EpisodeResult:
    """What one episode of a line-up gave.

    Attributes:
        seed: the episode seed.
        steps: steps after which LOS still held.
        tracking_time: steps * dt in s.
        winner: "evader" (LOS broke: termination) or "pursuer" (truncation at the step limit).
        broke_at: evader position where LOS broke, None if the pursuer won.
        start: agent id -> start position.
        trajectory: agent id -> (steps + 1, 2) positions at times 0, dt, ..., steps * dt when
            played with record=True (the positions where LOS broke are not in it: see
            `broke_at`), else None.
        evader_times: evader id -> its tracked time in s, with several evaders; None with one
            (then `tracking_time` is that evader's).
        escaped: evader id -> whether it escaped before the step limit; None likewise.
    """

    seed: int
    steps: int
    tracking_time: float
    winner: str
    broke_at: tuple[float, float] | None
    start: dict[str, tuple[float, float]]
    trajectory: dict[str, np.ndarray] | None = None
    evader_times: dict[str, float] | None = None
    escaped: dict[str, bool] | None = None

    @property
    def first_loss(self) -> float:
        """Time (s) until the first evader escaped: the smallest tracked time among the escaped
        ones; the whole tracked episode when none escaped (a censored value)."""
        times, gone = self.evader_times, self.escaped
        if not times or not gone:
            return self.tracking_time
        lost = [t for e, t in times.items() if gone.get(e)]
        return min(lost) if lost else max(times.values())

    @property
    def tracked_fraction(self) -> float:
        """Fraction of the evaders still tracked at the end (0 or 1 with one evader)."""
        if not self.escaped:
            return 0.0 if self.winner == "evader" else 1.0
        return sum(not g for g in self.escaped.values()) / len(self.escaped)

    def to_row(self, include_trajectory: bool = False) -> dict[str, Any]:
        """A JSON-safe dict (non-finite floats become None; trajectories only on request)."""
        row: dict[str, Any] = {
            "seed": int(self.seed),
            "steps": int(self.steps),
            "tracking_time": _json_float(self.tracking_time),
            "winner": self.winner,
            "broke_at": None if self.broke_at is None else [_json_float(v) for v in self.broke_at],
            "start": {a: [_json_float(v) for v in p] for a, p in self.start.items()},
        }
        if self.evader_times is not None and len(self.evader_times) > 1:
            row["evader_times"] = {e: _json_float(t) for e, t in self.evader_times.items()}
            row["escaped"] = {e: bool(g) for e, g in (self.escaped or {}).items()}
        if include_trajectory and self.trajectory is not None:
            row["trajectory"] = {a: np.asarray(t, dtype=float).round(6).tolist()
                                 for a, t in self.trajectory.items()}
        return row


def _json_float(value: float) -> float | None:
    v = float(value)
    return v if math.isfinite(v) else None


def _make_env(env_kwargs: Mapping[str, Any] | None) -> Any:
    from vistrack.envs.tracking import TrackingEnv

    return TrackingEnv(**dict(env_kwargs or {}))


def build_lineup(lineup: Mapping[str, str | Policy], agents: Iterable[str]) -> dict[str, Policy]:
    """Resolve a line-up to one `Policy` per env agent.

    Raises:
        ValueError: if the line-up does not name exactly the env's agents, or a ready policy
            object controls another agent than its key.
    """
    agents = list(agents)
    missing = [a for a in agents if a not in lineup]
    extra = [a for a in lineup if a not in agents]
    if missing or extra:
        raise InputError(f"line-up must name exactly the env's agents {agents}; "
                         f"missing {missing}, unknown {extra}")
    policies: dict[str, Policy] = {}
    for agent in agents:
        spec = lineup[agent]
        if isinstance(spec, str):
            policies[agent] = make(spec, agent)
        elif isinstance(spec, Policy):
            if getattr(spec, "agent", agent) != agent:
                raise InputError(f"line-up[{agent!r}] is a policy for {spec.agent!r}")
            policies[agent] = spec
        else:
            raise InputError(f"line-up[{agent!r}] must be a policy name, a model path or a Policy, "
                             f"got {type(spec).__name__}")
    return policies


def play(lineup: Mapping[str, str | Policy], seeds: Iterable[int], *,
         env_kwargs: Mapping[str, Any] | None = None,
         starts: Mapping[int, Start] | None = None,
         record: bool = False) -> Iterator[EpisodeResult]:
    """Play one episode per seed and yield its result as soon as it ends.

    Args:
        lineup: agent id -> registry name, model path or Policy.
        seeds: episode seeds (the env and every policy are reset with it).
        env_kwargs: `TrackingEnv` keyword arguments (map, v_p, v_e, dt, max_cycles, ...).
        starts: seed -> exact start positions {agent id or role: (x, y)}, passed to
            ``env.reset`` as options; seeds not in it start where the env samples them.
        record: keep every agent's positions in `EpisodeResult.trajectory`.

    Yields:
        One `EpisodeResult` per seed, in the order of `seeds`.
    """
    env = _make_env(env_kwargs)
    policies = build_lineup(lineup, env.possible_agents)
    try:
        for seed in seeds:
            yield _episode(env, policies, int(seed), None if starts is None else starts.get(seed), record)
    finally:
        env.close()


def _episode(env: Any, policies: Mapping[str, Policy], seed: int, start: Start | None,
             record: bool) -> EpisodeResult:
    from vistrack.envs.infos import WINNER_EVADER, WINNER_NAMES, WINNER_NONE

    evaders = [a for a in env.possible_agents if a.startswith("evader")]
    if len(evaders) > 1:
        return _team_episode(env, policies, seed, start, record, evaders)
    for policy in policies.values():
        policy.reset(seed=seed)
    options = None if start is None else {k: tuple(map(float, v)) for k, v in start.items()}
    obs, _ = env.reset(seed=seed, options=options)
    state = env.world_state()
    dt = float(state.dt)
    first = {a: (float(p[0]), float(p[1])) for a, p in state.positions.items()}
    track: dict[str, list[np.ndarray]] | None = (
        {a: [np.array(p, dtype=float)] for a, p in state.positions.items()} if record else None)
    steps = 0
    while True:
        actions = {a: policies[a].act(obs[a], state) for a in env.agents}
        obs, _, _, _, infos = env.step(actions)
        state = env.world_state()
        winner = next(iter(infos.values()))["winner"]  # the same for every agent
        if winner == WINNER_EVADER:
            e = next(iter(infos.values()))["broke_at"]
            return EpisodeResult(seed, steps, steps * dt, WINNER_NAMES[winner], (float(e[0]), float(e[1])),
                                 first, _stack(track))
        steps += 1
        if track is not None:
            for a, p in state.positions.items():
                track[a].append(np.array(p, dtype=float))
        if winner != WINNER_NONE:
            return EpisodeResult(seed, steps, steps * dt, WINNER_NAMES[winner], None, first, _stack(track))


def _team_episode(env: Any, policies: Mapping[str, Policy], seed: int, start: Start | None,
                  record: bool, evaders: list[str]) -> EpisodeResult:
    """`_episode` with several evaders: runs until no agent is left (see the module docstring)."""
    from vistrack.envs.infos import WINNER_EVADER, WINNER_NAMES

    for policy in policies.values():
        policy.reset(seed=seed)
    options = None if start is None else {k: tuple(map(float, v)) for k, v in start.items()}
    obs, infos = env.reset(seed=seed, options=options)
    state = env.world_state()
    first = {a: (float(p[0]), float(p[1])) for a, p in state.positions.items()}
    track: dict[str, list[np.ndarray]] | None = (
        {a: [np.array(p, dtype=float)] for a, p in state.positions.items()} if record else None)
    steps = 0
    team = env.possible_agents[0]  # pursuer_0: in the episode until it ends
    while env.agents:
        actions = {a: policies[a].act(obs[a], state) for a in env.agents}
        obs, _, _, _, infos = env.step(actions)
        state = env.world_state()
        if infos[team]["winner"] != WINNER_EVADER:
            steps += 1
            if track is not None:
                for a, p in state.positions.items():
                    track[a].append(np.array(p, dtype=float))
    info = infos[team]
    times = {e: float(t) for e, t in zip(evaders, info["tracked_times"], strict=True)}
    gone = {e: bool(g) for e, g in zip(evaders, info["escaped"], strict=True)}
    b = info["broke_at"]
    broke = (float(b[0]), float(b[1])) if any(gone.values()) else None
    return EpisodeResult(seed, steps, float(np.mean(list(times.values()))), WINNER_NAMES[info["winner"]],
                         broke, first, _stack(track), times, gone)


def _stack(track: dict[str, list[np.ndarray]] | None) -> dict[str, np.ndarray] | None:
    return None if track is None else {a: np.stack(ps) for a, ps in track.items()}
