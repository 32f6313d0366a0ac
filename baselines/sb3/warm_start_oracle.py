"""The per-start oracle teacher of the warm start: of several teachers, clone on each start the one
that escapes from it soonest (``TrainConfig.warm_start = "tangent,adversary"``).

No single script is best everywhere: on the corner map at radius 0.01, `tangent` and the adversary
escape from 259 and 254 of #12's 300 goal starts, but from 270 between them (16 starts only
`tangent` escapes, 11 only the adversary; docs/learning.md). A learner that picks the right one
per start can beat both, and the start is what it observes when it picks. So the data are
labelled by an oracle that knows, for each training start, which teacher escapes from it sooner:

1. every teacher plays the training worlds with the same seed (`warm_start.collect`). The batched
   env draws world i's k-th episode start from world i's own stream, whatever plays, so the
   collections meet the same starts episode by episode, (world i, episode k) naming one start in
   all of them (tested);
2. per start, the teacher that escaped in the fewest decisions is chosen (ties: the first listed);
   where none escaped (every episode ran to the step limit) the first teacher is chosen; a start
   whose best teacher the collections cannot tell (an episode cut by the end of the collection
   that might still have escaped sooner) is dropped;
3. the clone is fitted to each chosen teacher's own decisions on its starts (and the critic to
   their returns);
4. each DAgger round plays every teacher again on fresh seeds (the oracle's choices there), then
   lets the clone play those seeds while every teacher labels each state it reaches; the label
   kept is that of the start's chosen teacher, and the samples of undecided starts are dropped.

The oracle is an evader's (it compares escape times): a pursuer learner gets one teacher.
Training starts only: the collections' seeds are the warm start's (`train.WARM_SEED` on), never
the evaluation seeds.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from vistrack.envs.errors import InputError

if TYPE_CHECKING:
    from vistrack.baselines.sb3.warm_start import WarmStartResult


def outcomes(run: dict[str, np.ndarray]) -> dict[tuple[int, int], tuple[int, bool, bool]]:
    """(world, episode index) -> (decisions, won, finished) of one collection's episodes."""
    return {(int(i), int(k)): (int(n), bool(w), bool(f)) for i, k, n, w, f in
            zip(run["ep_world"], run["ep_index"], run["ep_decisions"], run["ep_won"], run["ep_finished"],
                strict=True)}


def best_teacher(results: Sequence[tuple[int, bool, bool] | None]) -> int | None:
    """The teacher that escapes soonest from one start, given each teacher's (decisions, won,
    finished) there (None: it never reached the start); None where the collections cannot tell.

    An episode that finished with an escape after d decisions took d; one that finished without
    ran to the step limit (never escaped); one still running after d decisions (cut by the end of
    the collection, or never reached: d = 0) escapes after more than d or never.
    """
    escapes = [(r[0], j) for j, r in enumerate(results) if r is not None and r[2] and r[1]]
    if escapes:
        t, j = min(escapes)
        cut = [r[0] if r is not None else 0 for r in results if r is None or not r[2]]
        return j if all(d >= t for d in cut) else None
    if all(r is not None and r[2] for r in results):
        return 0  # nobody escapes from it: the first teacher
    return None


def choices(runs: Sequence[dict[str, np.ndarray]]) -> dict[tuple[int, int], int]:
    """Per start (world, episode index) met by the collections `runs` (one per teacher, one seed),
    the index of the teacher to clone there (`best_teacher`; undecided starts left out)."""
    per = [outcomes(run) for run in runs]
    starts = set().union(*per)
    picked = {s: best_teacher([p.get(s) for p in per]) for s in starts}
    return {s: j for s, j in picked.items() if j is not None}


def _chosen_mask(run: dict[str, np.ndarray], choice: dict[tuple[int, int], int], j: int | None) -> np.ndarray:
    """Decisions of `run` on starts whose choice is `j` (None: on any decided start)."""
    keys = zip(run["world"].tolist(), run["episode"].tolist(), strict=True)
    return np.array([choice.get(key, -1) == j if j is not None else key in choice for key in keys], dtype=bool)


def oracle_data(runs: Sequence[dict[str, np.ndarray]], choice: dict[tuple[int, int], int]) -> dict[str, np.ndarray]:
    """Behaviour-cloning data: each teacher's own decisions and returns on the starts chosen for it."""
    parts: dict[str, list[np.ndarray]] = {"obs": [], "actions": [], "returns": [], "returns_obs": []}
    for j, run in enumerate(runs):
        m = _chosen_mask(run, choice, j)
        parts["obs"].append(run["obs"][m])
        parts["actions"].append(run["actions"][m])
        v = m & run["valid"]
        parts["returns"].append(run["all_returns"][v])
        parts["returns_obs"].append(run["obs"][v])
    return {k: np.concatenate(v) for k, v in parts.items()}


def dagger_data(played: dict[str, np.ndarray], choice: dict[tuple[int, int], int]) -> dict[str, np.ndarray]:
    """The clone's states on decided starts, each labelled by the start's chosen teacher
    (`played`: a collection by the clone with every teacher labelling); returns: the clone's own."""
    m = _chosen_mask(played, choice, None)
    idx = np.flatnonzero(m)
    which = np.array([choice[(int(played["world"][n]), int(played["episode"][n]))] for n in idx], dtype=np.int64)
    actions = played["labels"][which, idx] if len(idx) else np.zeros((0, 2), np.float32)
    return {"obs": played["obs"][m], "actions": actions, "returns": played["returns"],
            "returns_obs": played["returns_obs"]}


def oracle_warm_start(model: Any, venv: Any, teachers: Sequence[str], decisions: int, epochs: int,
                      gamma: float, seed: int, dagger_rounds: int = 0) -> WarmStartResult:
    """Clone the per-start oracle over `teachers` into `model`'s policy (module docstring).

    Raises:
        InputError: `venv` is not a `BatchVecEnv`, the learner is a pursuer, or a teacher is not an evader policy.

    Returns:
        `WarmStartResult`: ``teacher`` the comma-joined names, ``teacher_win_rate`` the oracle's
        escape rate over its decided starts, ``chosen`` how many of them each teacher got,
        ``teacher_win_rates`` each teacher's own rate on those starts, ``undecided`` the starts dropped.
    """
    from vistrack.baselines.sb3.batch_vec_env import BatchVecEnv
    from vistrack.baselines.sb3.warm_start import WarmStartResult, _deterministic, _merge, collect, fit  # noqa: F811
    from vistrack.policies.registry import make

    names = list(teachers)
    if not isinstance(venv, BatchVecEnv):
        raise InputError("--warm-start needs the batched VecEnv (--vec batch, every opponent with a vectorised form)")
    if venv.role != "evader":
        raise InputError(f"--warm-start {','.join(names)!r}: several teachers (the per-start oracle, which clones the "
                         "one that escapes soonest) are for an evader learner; give a pursuer one teacher")
    for name in names:
        make(name, venv.learner)  # a bad name or role: the registry's one-line error
    t0 = time.perf_counter()
    runs = [collect(venv, name, decisions, gamma, seed) for name in names]
    choice = choices(runs)
    data = oracle_data(runs, choice)
    summary = _summary(runs, choice, len(names))
    a_err, v_err = fit(model.policy, data, epochs, seed)
    clone_rates, undecided = [], summary["undecided"]
    for k in range(1, dagger_rounds + 1):
        s = seed + 1000 * k
        round_choice = choices([collect(venv, name, decisions, gamma, s) for name in names])
        played = collect(venv, names, decisions, gamma, s, actor=_deterministic(model))
        clone_rates.append(int(played["wins"]) / max(1, int(played["episodes"])))
        undecided += len(outcomes(played).keys() - round_choice.keys())
        data = _merge(data, {**dagger_data(played, round_choice), "episodes": played["episodes"],
                             "wins": played["wins"]})
        a_err, v_err = fit(model.policy, data, epochs, seed + k)
    return WarmStartResult(",".join(names), len(data["obs"]), summary["starts"], summary["rate"], a_err, v_err,
                           time.perf_counter() - t0, dagger_rounds, tuple(clone_rates),
                           chosen=summary["chosen"], teacher_win_rates=summary["teacher_rates"],
                           undecided=undecided)


def _summary(runs: Sequence[dict[str, np.ndarray]], choice: dict[tuple[int, int], int], n: int) -> dict[str, Any]:
    """The oracle's decided starts: how many, its escape rate, each teacher's count and rate there."""
    per = [outcomes(run) for run in runs]
    starts = set().union(*per)
    won = [[bool(p[s][1] and p[s][2]) for s in choice] for p in per]
    best = [won[choice[s]][m] for m, s in enumerate(choice)]
    rate = sum(best) / max(1, len(best))
    return {"starts": len(choice), "undecided": len(starts) - len(choice), "rate": rate,
            "chosen": tuple(sum(1 for j in choice.values() if j == t) for t in range(n)),
            "teacher_rates": tuple(round(sum(w) / max(1, len(w)), 6) if w else math.nan for w in won)}
