"""Warm start: behaviour cloning of a teacher policy before PPO (`TrainConfig.warm_start`).

The learner starts where a script is and PPO improves on it: a learned evader that starts from
random weights spends most of a short budget rediscovering what `to-corner` already does
("run to a corner the pursuer cannot see around, then round it"), and docs/learning.md shows
it rarely catches up within 15 minutes. Here, before learning, the teacher (any registered
policy of the learner's role with a batched form, e.g. ``"to-corner"``) plays the training
env's worlds (`BatchVecEnv`: the same opponents, action repeat and shaping) for `decisions`
learner decisions, and the policy is fitted to it by regression:

* the actor's Gaussian mean to the teacher's action (mean squared error), so the deterministic
  policy the model plays with is the teacher's (up to the fit);
* the critic to the discounted returns of the (shaped) rewards the teacher collected, so PPO's
  first advantages are not those of a random value function (which would undo the clone in the
  first update); returns of episodes still running at the end of collection are dropped;
* the log standard deviation is left as the policy has it (``log_std_init``): PPO explores
  around the clone from the start.

The teacher's actions are the labels at the decisions where the learner will decide (every
`action_repeat` env steps), from the observations the learner sees. The fit is plain Adam on
minibatches; the time it takes counts against the run's time budget (`train`).

A clone fitted on the teacher's own states only drifts, once it plays, into states the teacher
never visited, where its errors compound (Ross, Gordon and Bagnell 2011): against
`max-min-escape` on `pillars` the clone of `to-corner` escaped 86% of 100 evaluation episodes
while the teacher escaped 96% of its collection episodes. With ``dagger_rounds`` > 0 each round
(DAgger) lets the clone play the worlds (its deterministic action), labels every state it
reaches with the teacher's action there (the teacher runs alongside on the same states), adds
them to the data and refits from the current weights; the critic is fitted to the returns of
the clone's own rounds too (the policy PPO starts from).

Several teachers (``"tangent,adversary"``) make the per-start oracle of
`vistrack.baselines.sb3.warm_start_oracle`: on each training start the teacher that escapes from it
soonest is cloned (`train` dispatches there; `collect` records what it needs: each decision's world
and episode, every episode's length, outcome and start).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from vistrack.envs.errors import InputError


@dataclass(frozen=True)
class WarmStartResult:
    """What the warm start did: samples, the teacher's escape rate while collecting, fit errors, seconds."""

    teacher: str
    decisions: int
    episodes: int
    teacher_win_rate: float
    action_mse: float
    value_mse: float
    seconds: float
    dagger_rounds: int = 0
    clone_win_rates: tuple[float, ...] = ()
    """The clone's escape rate while it played each DAgger round's collection (before its refit)."""
    chosen: tuple[int, ...] = ()
    """Several teachers (the per-start oracle, `warm_start_oracle`): the starts each was cloned on."""
    teacher_win_rates: tuple[float, ...] = ()
    """Several teachers: each one's own escape rate on the oracle's starts (`teacher_win_rate`: the oracle's)."""
    undecided: int = 0
    """Several teachers: starts dropped because the collections could not tell which teacher escapes sooner."""

    def to_dict(self) -> dict[str, Any]:
        return {k: (round(v, 6) if isinstance(v, float) else [round(x, 6) for x in v] if isinstance(v, tuple) else v)
                for k, v in self.__dict__.items()}


def collect(venv: Any, teacher: str | Sequence[str], decisions: int, gamma: float, seed: int,
            actor: Any = None) -> dict[str, np.ndarray]:
    """Play `teacher` in the worlds of `venv` (a `BatchVecEnv`) for about `decisions` decisions.

    With `actor` (``actor(obs) -> (B, 2) actions``, e.g. the clone's deterministic policy) the
    worlds are played by it instead, the teacher labelling every state with the action it would
    take there (DAgger); the returns and wins are then the actor's. With several teachers (a
    sequence of names) the first plays (without `actor`) and every one labels each state.

    The worlds are seeded with `seed` (world i: ``seed + i``), and the k-th episode start of world
    i is a function of the seed alone, whatever plays (the batched env's per-world streams), so
    collections of different teachers with one seed play the same starts episode by episode:
    the per-start oracle (`vistrack.baselines.sb3.warm_start_oracle`) rests on it.

    Returns:
        {"obs": (N, D), "actions": (N, 2), "returns": (M,), "returns_obs": (M, D), "episodes": (),
        "wins": ()}: every decision's observation and (first) teacher's action; discounted returns
        (of the rewards the learner would get, shaping included) for the decisions of finished
        episodes. Also per decision "world", "episode" (the world's episode index k) and "valid"
        (its episode finished, where "returns" has its return: ``returns == all_returns[valid]``);
        per episode "ep_world", "ep_index", "ep_decisions" (its length in decisions, so far for
        one still running), "ep_won", "ep_finished", "ep_start" (every agent's start position, in
        the order of ``venv.agents``); with several teachers "labels" (C, N, 2).
    """
    from vistrack.envs.infos import WINNER_EVADER, WINNER_PURSUER
    from vistrack.policies import make_batch

    names = [teacher] if isinstance(teacher, str) else list(teacher)
    win_code = WINNER_EVADER if venv.role == "evader" else WINNER_PURSUER
    pols = [make_batch(name, venv.learner) for name in names]
    b = venv.num_envs
    venv.seed(seed)
    obs = venv.reset()
    for pol in pols:
        pol.reset(seed=seed)
    steps = max(1, -(-decisions // b))
    all_obs, all_act, all_rew, all_k = [], [], [], []
    done_at = np.zeros((steps, b), dtype=bool)
    ep_k, ep_len = np.zeros(b, dtype=np.int64), np.zeros(b, dtype=np.int64)
    ended: list[tuple[int, int, int, bool]] = []
    begun: dict[tuple[int, int], np.ndarray] = {}
    _starts(venv, np.arange(b), ep_k, begun)
    for k in range(steps):
        state = venv.world_state()
        labels = np.stack([np.asarray(pol.act(obs, state), dtype=np.float32) for pol in pols])
        all_obs.append(obs)
        all_act.append(labels)
        all_k.append(ep_k.copy())
        played = labels[0] if actor is None else np.asarray(actor(obs), dtype=np.float32)
        obs, reward, dones, infos = venv.step(played)
        all_rew.append(reward)
        done_at[k] = dones
        ep_len += 1
        for i in np.flatnonzero(dones):
            ended.append((int(i), int(ep_k[i]), int(ep_len[i]), infos[i].get("winner", 0) == win_code))
            ep_k[i] += 1
            ep_len[i] = 0
        for pol in pols:
            pol.reset(mask=dones)
        if dones.any() and k + 1 < steps:
            _starts(venv, np.flatnonzero(dones), ep_k, begun)
    running = [(i, int(ep_k[i]), int(ep_len[i]), False) for i in range(b) if ep_len[i]]
    returns, valid = _discounted(np.stack(all_rew), done_at, gamma)
    o, act = np.stack(all_obs), np.stack(all_act, axis=1)  # (T, B, D), (C, T, B, 2)
    eps = np.array(ended + running, dtype=np.int64).reshape(-1, 4)
    out = {"obs": o.reshape(-1, o.shape[-1]), "actions": act[0].reshape(-1, 2),
           "returns": returns[valid], "returns_obs": o[valid], "episodes": np.asarray(len(ended)),
           "wins": np.asarray(sum(won for *_, won in ended)),
           "world": np.broadcast_to(np.arange(b), (steps, b)).reshape(-1), "episode": np.stack(all_k).reshape(-1),
           "valid": valid.reshape(-1), "all_returns": returns.reshape(-1),
           "ep_world": eps[:, 0], "ep_index": eps[:, 1], "ep_decisions": eps[:, 2], "ep_won": eps[:, 3].astype(bool),
           "ep_finished": np.arange(len(eps)) < len(ended),
           "ep_start": np.array([begun[(int(i), int(k))] for i, k in eps[:, :2]]).reshape(len(eps), -1, 2)}
    if len(names) > 1:
        out["labels"] = act.reshape(len(names), -1, 2)
    return out


def _starts(venv: Any, rows: np.ndarray, ep_k: np.ndarray, begun: dict[tuple[int, int], np.ndarray]) -> None:
    """Record the start positions of the episodes beginning in worlds `rows` (episode index `ep_k`)."""
    state = venv.world_state()
    for i in rows:
        pos = state.world(int(i)).positions
        begun[(int(i), int(ep_k[i]))] = np.array([pos[a] for a in venv.agents], dtype=float)


def _discounted(rewards: np.ndarray, done: np.ndarray, gamma: float) -> tuple[np.ndarray, np.ndarray]:
    """(T, B) discounted returns within episodes and where they are complete (the episode ended)."""
    t_len, b = rewards.shape
    out = np.zeros((t_len, b))
    valid = np.zeros((t_len, b), dtype=bool)
    acc = np.zeros(b)
    complete = np.zeros(b, dtype=bool)
    for t in range(t_len - 1, -1, -1):
        acc = np.where(done[t], 0.0, acc)
        complete = complete | done[t]
        acc = rewards[t] + gamma * acc
        out[t], valid[t] = acc, complete
    return out, valid


def fit(policy: Any, data: dict[str, np.ndarray], epochs: int, seed: int, batch_size: int = 256,
        learning_rate: float = 1e-3) -> tuple[float, float]:
    """Regress `policy`'s action mean on the teacher's actions and its value on the returns.

    Returns:
        (action MSE, value MSE) over all samples after the last epoch.
    """
    import torch

    gen = torch.Generator().manual_seed(seed)
    obs = torch.as_tensor(data["obs"], dtype=torch.float32)
    act = torch.as_tensor(data["actions"], dtype=torch.float32)
    v_obs = torch.as_tensor(data["returns_obs"], dtype=torch.float32)
    ret = torch.as_tensor(data["returns"], dtype=torch.float32).reshape(-1, 1)
    params = [p for name, p in policy.named_parameters() if name != "log_std"]
    opt = torch.optim.Adam(params, lr=learning_rate)
    n, m = len(obs), len(v_obs)
    for _ in range(epochs):
        perm = torch.randperm(n, generator=gen)
        vperm = torch.randperm(m, generator=gen) if m else None
        for start in range(0, n, batch_size):
            idx = perm[start:start + batch_size]
            loss = ((policy.get_distribution(obs[idx]).distribution.mean - act[idx]) ** 2).sum(-1).mean()
            if vperm is not None:
                j = vperm[torch.arange(start, start + len(idx)) % m]
                loss = loss + 0.5 * ((policy.predict_values(v_obs[j]) - ret[j]) ** 2).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
    with torch.no_grad():
        a_err = float(((policy.get_distribution(obs).distribution.mean - act) ** 2).sum(-1).mean())
        v_err = float(((policy.predict_values(v_obs) - ret) ** 2).mean()) if m else float("nan")
    return a_err, v_err


def _merge(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Two collections as one data set (the samples of both; episodes and wins: `b`'s, the latest play)."""
    out = {k: np.concatenate([a[k], b[k]]) for k in ("obs", "actions", "returns", "returns_obs")}
    return {**out, "episodes": b["episodes"], "wins": b["wins"]}


def warm_start(model: Any, venv: Any, teacher: str, decisions: int, epochs: int, gamma: float,
               seed: int, dagger_rounds: int = 0) -> WarmStartResult:
    """Clone `teacher` into `model`'s policy on `venv`'s worlds (see the module docstring).

    Raises:
        InputError: `venv` is not a `BatchVecEnv`, or the teacher is not a policy of the learner's role.
    """
    from vistrack.baselines.sb3.batch_vec_env import BatchVecEnv
    from vistrack.policies.registry import make

    if not isinstance(venv, BatchVecEnv):
        raise InputError("--warm-start needs the batched VecEnv (--vec batch, every opponent with a vectorised form)")
    make(teacher, venv.learner)  # a bad name or role: the registry's one-line error
    t0 = time.perf_counter()
    data = collect(venv, teacher, decisions, gamma, seed)
    n_ep, wins = int(data["episodes"]), int(data["wins"])
    a_err, v_err = fit(model.policy, data, epochs, seed)
    clone_rates = []
    for k in range(1, dagger_rounds + 1):  # the clone plays, the teacher labels, refit on everything
        played = collect(venv, teacher, decisions, gamma, seed + 1000 * k, actor=_deterministic(model))
        clone_rates.append(int(played["wins"]) / max(1, int(played["episodes"])))
        data = _merge(data, played)
        a_err, v_err = fit(model.policy, data, epochs, seed + k)
    return WarmStartResult(teacher, len(data["obs"]), n_ep, wins / max(1, n_ep), a_err, v_err,
                           time.perf_counter() - t0, dagger_rounds, tuple(clone_rates))


def teacher_names(teacher: str) -> list[str]:
    """The teachers of ``TrainConfig.warm_start``: one name, or several separated by commas (the
    per-start oracle over them, `vistrack.baselines.sb3.warm_start_oracle`).

    Raises:
        InputError: no name, or one named twice.
    """
    names = [n.strip() for n in str(teacher).split(",")]
    if not all(names):
        raise InputError(f"--warm-start {teacher!r}: an empty teacher name (give NAME or NAME,NAME,...)")
    if len(set(names)) < len(names):
        raise InputError(f"--warm-start {teacher!r}: a teacher named twice")
    return names


def _deterministic(model: Any) -> Any:
    """`model`'s deterministic action on a batch of observations (clipped to the action box, as SB3 plays)."""

    def act(obs: np.ndarray) -> np.ndarray:
        action, _ = model.predict(obs, deterministic=True)
        return np.clip(action, -1.0, 1.0)

    return act
