"""A model-predictive pursuer team ("team-mpc"): `team-field-time`, and where the world is
threatened, short plans chosen by batched rollouts against scripted evader *models*.

World frame and units as in `vistrack.envs.state`; one evader (n x 1 settings). Every `every`
steps of the episode (0.5 s by default) the team copies the world into a rollout batch
(`BatchTrackingEnv.reset_to`: the positions, at rest) and plays `team-field-time` from it for
`horizon` steps (2 s) against each evader model (by default the scripts `tangent`, `to-corner`
and `team-split`, deterministic memoryless functions of the world state, so a copy of a world
plays as the world would against that script):

* if every model stays tracked to the horizon, the team plays `team-field-time` until the next
  decision;
* otherwise the world is *threatened*: the team rolls out plans, each held for `hold` steps at
  full speed and followed by `team-field-time` to the horizon: "single" (default) one pursuer
  holds one of `headings` headings while its teammates play `team-field-time` (n * headings
  plans), "joint" every pursuer one of the headings (headings ** n plans, the oracle of
  `scripts/team_oracle.py`). It holds the best plan if its worst case over the models keeps the
  evader longer than `team-field-time`'s worst case. A plan's score is its worst over the models
  (steps the evader stays tracked, then steps every pursuer sees it). The cost cut: every plan
  is rolled out against the world's most threatening model only (the one `team-field-time`
  lost soonest), and only the `top` best plans there go on to the other models (`top` >= the
  number of plans: the full worst case).

It never reads the evader's policy: what it plans with is the world state (positions) and its
fixed models, whatever the real evader is (a learned evader, a script outside the models).
Against an evader that *is* one of its models its prediction of that model is exact.

Decentralised as the other team pursuers: the decision is a pure function of the positions, so
every pursuer computes the same plan from the same snapshot; teammates handed one snapshot
object share one computation (`decide_shared`). Its cost is that of the rollouts:
``len(models) * horizon`` world-steps of three policies per world and decision, and ``(plans +
top * (len(models) - 1)) * horizon`` more in a threatened world; the batched form
(`vistrack.policies.batch.team_mpc`) plans all deciding worlds of a batch in one rollout batch
per model.
"""

from __future__ import annotations

import importlib
from collections import OrderedDict
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from vistrack.envs.state import WorldState
from vistrack.policies.team_pursuers import TeamPursuer

MODEL_CHOICES = ("tangent", "to-corner", "team-split")
"""Evader models a rollout reproduces exactly: scripted, deterministic, memoryless."""
TEAM = "team-field-time"
PLAN_KINDS = ("single", "joint")
PAD = 64
"""Rollout batches are padded to a multiple of this (copies of their first world), so that a
few batch sizes serve every decision."""


@dataclass(frozen=True)
class MPCParams:
    """The planner's parameters (see the module docstring)."""

    models: tuple[str, ...] = MODEL_CHOICES
    every: int = 10
    hold: int = 10
    horizon: int = 40
    headings: int = 8
    top: int = 4
    plans: str = "single"

    def __post_init__(self) -> None:
        if self.plans not in PLAN_KINDS:
            raise ValueError(f"plans must be one of {PLAN_KINDS}, got {self.plans!r}")
        if not self.models or any(m not in MODEL_CHOICES for m in self.models):
            raise ValueError(f"models must be a non-empty subset of {MODEL_CHOICES}, got {self.models!r}")
        for name in ("every", "hold", "horizon", "headings", "top"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | np.integer) or v < 1:
                raise ValueError(f"{name} must be an int >= 1, got {v!r}")
        if self.hold > self.every or self.horizon < self.every:
            raise ValueError(f"hold must lie in [1, every] and horizon must be >= every, got hold={self.hold}, "
                             f"every={self.every}, horizon={self.horizon}")


def joint_plans(k: int, n: int, kind: str = "joint") -> np.ndarray:
    """(K, n, 2) float32 plans, headings at angles 2 pi j / k at full speed. "joint": every
    pursuer one of the k headings (K = k ** n; plan index sum_i j_i * k ** (n - 1 - i));
    "single": one pursuer holds one of the k headings and its teammates play
    `team-field-time` (their rows NaN; K = n * k, plan index i * k + j)."""
    a = 2 * np.pi * np.arange(k) / k
    h = np.stack([np.cos(a), np.sin(a)], axis=1)
    if kind == "single":
        out = np.full((n * k, n, 2), np.nan)
        for i in range(n):
            out[i * k:(i + 1) * k, i] = h
        return out.astype(np.float32)
    idx = np.stack(np.meshgrid(*[np.arange(k)] * n, indexing="ij"), axis=-1).reshape(-1, n)
    return h[idx].astype(np.float32)


@dataclass
class Planner:
    """Rollouts and decisions of one game (map, speeds, dt, radius, n pursuers, one evader)."""

    params: MPCParams
    game: tuple[Any, float, float, float, float, int]   # (map, dt, radius, v_p, v_e, n)
    plans: np.ndarray = field(init=False, repr=False)
    stats: dict[str, int] = field(default_factory=lambda: {"decisions": 0, "threatened": 0, "taken": 0,
                                                          "rollout_steps": 0})
    _envs: OrderedDict = field(default_factory=OrderedDict, init=False, repr=False)

    def __post_init__(self) -> None:
        n = self.game[5]
        if self.params.plans == "joint" and self.params.headings ** n > 4096:
            raise ValueError(f"team-mpc: {self.params.headings} headings for {n} pursuers are "
                             f"{self.params.headings ** n} joint plans (at most 4096)")
        self.plans = joint_plans(self.params.headings, n, self.params.plans)

    def _env(self, size: int, model: str) -> tuple[Any, dict[str, Any]]:
        key = (size, model)
        if key not in self._envs:
            from vistrack.envs import BatchTrackingEnv

            make_batch = _batch_module("vistrack.policies.batch").make_batch

            map_, dt, radius, v_p, v_e, n = self.game
            env = BatchTrackingEnv(size, map=map_, n_pursuers=n, v_p=v_p, v_e=v_e, dt=dt, radius=radius,
                                   autoreset=False, max_cycles=self.params.horizon)
            env.reset(seed=0)
            pols = {a: make_batch(TEAM if a.startswith("pursuer") else model, a) for a in env.possible_agents}
            self._envs[key] = (env, pols)
            while len(self._envs) > 8:
                self._envs.popitem(last=False)
        self._envs.move_to_end(key)
        return self._envs[key]

    def rollout(self, pos: np.ndarray, model: str, plans: np.ndarray | None = None) -> np.ndarray:
        """(R,) scores of rollouts from positions `pos` (R, A, 2) against `model`: survived steps
        * (horizon + 1) + steps every pursuer sees the evader; the pursuers hold `plans` (R, n, 2)
        for `hold` steps (None: `team-field-time` throughout)."""
        r, h, n = len(pos), self.params.horizon, self.game[5]
        size = max(PAD, -(-r // PAD) * PAD)
        padded = np.concatenate([pos, np.repeat(pos[:1], size - r, axis=0)]) if size > r else pos
        env, pols = self._env(size, model)
        obs = env.reset_to(padded)
        for p in pols.values():
            p.reset(seed=0)
        both = np.zeros(size, dtype=np.int64)
        if plans is not None:
            plans = np.concatenate([plans, np.repeat(plans[:1], size - r, axis=0)]) if size > r else plans
        for t in range(h):
            state = env.world_state()
            acts = {a: p.act(obs[a], state) for a, p in pols.items()}
            if plans is not None and t < self.params.hold:
                for i in range(n):
                    a = f"pursuer_{i}"
                    mine = np.where(np.isnan(plans[:, i]), acts[a], plans[:, i])
                    acts[a] = np.where(state.done[:, None], 0.0, mine).astype(np.float32)
            obs = env.step(acts)[0]
            both += ~env.done & env.los[:, n, :n].all(axis=1)
            if env.done.all():
                break
        self.stats["rollout_steps"] += r * h
        escaped = env.world_state().escaped[:, 0]
        surv = np.where(escaped, env.steps, h)
        return (surv * (h + 1) + both)[:r]

    def decide(self, pos: np.ndarray) -> np.ndarray:
        """(L,) the joint plan index each world at `pos` (L, A, 2) holds, -1: `team-field-time`
        (also for a world the rollout env cannot start from, e.g. a disc inside an obstacle in a
        hand-made state: `reset_to` refuses it, and that world plays the field)."""
        try:
            return self._decide(pos)
        except ValueError:
            if len(pos) == 1:
                return np.full(1, -1, dtype=np.int64)
            return np.concatenate([self.decide(pos[i:i + 1]) for i in range(len(pos))])

    def _decide(self, pos: np.ndarray) -> np.ndarray:
        prm, h = self.params, self.params.horizon
        pos = np.ascontiguousarray(pos, dtype=np.float64)
        plan = np.full(len(pos), -1, dtype=np.int64)
        self.stats["decisions"] += len(pos)
        if not len(pos):
            return plan
        team = np.stack([self.rollout(pos, m) for m in prm.models])          # (M, L)
        base = team.min(axis=0) // (h + 1)
        bad = np.flatnonzero(base < h)
        self.stats["threatened"] += len(bad)
        k = len(self.plans)
        top = min(prm.top, k)
        worst = np.argmin(team[:, bad], axis=0)                                # each world's most threatening model
        for j, model in enumerate(prm.models):
            w = bad[worst == j]
            if not len(w):
                continue
            first = self.rollout(np.repeat(pos[w], k, axis=0), model, np.tile(self.plans, (len(w), 1, 1)))
            first = first.reshape(len(w), k)
            order = np.lexsort((np.broadcast_to(np.arange(k), first.shape), -first), axis=1)[:, :top]   # (W, top)
            score = np.take_along_axis(first, order, axis=1)
            for other in prm.models:
                if other == model:
                    continue
                got = self.rollout(np.repeat(pos[w], top, axis=0), other, self.plans[order.reshape(-1)])
                score = np.minimum(score, got.reshape(len(w), top))
            best = np.argmax(score, axis=1)
            better = score[np.arange(len(w)), best] // (h + 1) > base[w]
            plan[w[better]] = order[np.arange(len(w)), best][better]
            self.stats["taken"] += int(better.sum())
        return plan


_PLANNERS: OrderedDict = OrderedDict()
_SHARED: list = []


def planner(params: MPCParams, game: tuple) -> Planner:
    """The process's planner of (params, game): teammates and both forms share its rollout envs."""
    key = (params, id(game[0]), *game[1:])
    if key not in _PLANNERS:
        _PLANNERS[key] = Planner(params, game)
        while len(_PLANNERS) > 4:
            _PLANNERS.popitem(last=False)
    return _PLANNERS[key]


def decide_shared(plan: Planner, snapshot: object, pos: np.ndarray) -> np.ndarray:
    """`plan.decide(pos)`, computed once for teammates handed the same `snapshot` object and
    positions (the last few decisions are kept)."""
    key = (id(plan), id(snapshot), pos.shape, pos.tobytes())
    for k, snap, out in _SHARED:
        if k == key and snap is snapshot:
            return out
    out = plan.decide(pos)
    _SHARED.append((key, snapshot, out))
    del _SHARED[:-4]
    return out


class TeamMPC:
    """One member of a model-predictive pursuer team (see the module docstring).

    Args:
        agent: the pursuer it drives.
        **params: `MPCParams`' fields: models (the evader models it plans against, a subset of
            `MODEL_CHOICES`; one name or several), every (steps between decisions), hold (steps a
            plan's headings are held, <= every), horizon (rollout steps), headings (per
            pursuer), plans ("single": one pursuer deviates, n * headings plans; "joint":
            headings ** n), top (plans of the first model's rollouts that go on to the others).
    """

    def __init__(self, agent: str, **params: Any) -> None:
        models = params.pop("models", MODEL_CHOICES)
        self.agent = agent
        self.params = MPCParams(models=(models,) if isinstance(models, str) else tuple(models), **params)
        self._plan: np.ndarray | None = None
        self._team: Any = None

    def __repr__(self) -> str:
        return f"TeamMPC({self.agent!r}, {self.params})"

    def reset(self, seed: int | None = None) -> None:
        self._plan = None
        self._team = TeamPursuer(self.agent, mode="field-time")

    def act(self, obs: np.ndarray, state: WorldState) -> np.ndarray:
        if self._team is None:
            self.reset()
        pursuers = sorted((a for a in state.max_speeds if a.startswith("pursuer")), key=_index)
        evaders = [a for a in state.max_speeds if a.startswith("evader")]
        if len(evaders) != 1:
            raise ValueError(f"team-mpc plans against one evader; this env has {len(evaders)}")
        step = int(round(state.time / state.dt))
        if step % self.params.every == 0:
            game = (state.map, float(state.dt), float(state.radius), float(state.max_speeds[pursuers[0]]),
                    float(state.max_speeds[evaders[0]]), len(pursuers))
            p = planner(self.params, game)
            pos = np.array([[state.positions[a] for a in [*pursuers, evaders[0]]]], dtype=np.float64)
            k = int(decide_shared(p, state, pos)[0])
            self._plan = p.plans[k, pursuers.index(self.agent)].copy() if k >= 0 else None
        if self._plan is not None and step % self.params.every < self.params.hold and not np.isnan(self._plan).any():
            return self._plan.copy()
        return self._team.act(obs, state)

    def batch_form(self) -> Any:
        return _batch_module("vistrack.policies.batch.team_mpc").BatchTeamMPC(self)


def _batch_module(name: str) -> Any:
    """The batched package, loaded when first needed: it imports this module (for its batched
    form), and `vistrack.policies.builtin` imports this one, so a module-level import would
    make the registry, the batch package and this module a cycle."""
    return importlib.import_module(name)


def _index(agent: str) -> int:
    return int(agent.rsplit("_", 1)[1])

