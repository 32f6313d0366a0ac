"""An oracle team of pursuers that knows the evader's policy: how many starts can a team keep at all?

Issue #14's 2 x 1 goal asks coordinated pursuers to beat two independent `field-time` pursuers.
They are level on the same starts; this script measures what any team could gain there. The
oracle plays the same starts (`team_goals.py`'s: seeds 0..N-1 of the setting's env, 30 s), knows
the evader's policy exactly (a scripted evader is a deterministic, memoryless function of the
world state) and plans the pursuers' joint headings by batched rollouts on `BatchTrackingEnv`,
receding horizon:

* every `--every` steps, each world still in play is copied into a rollout batch (positions and
  sight; the other state of a world does not change what a memoryless policy does) and
  `team-field-time` is played from it against the evader for `--horizon` steps. If it keeps the
  evader that long, the oracle plays `team-field-time` until the next decision;
* otherwise (the world is *threatened*) it tries every joint plan of a set: each pursuer holds
  one of `--headings` headings at full speed for `--hold` steps, then `team-field-time` to the
  horizon (8 x 8 = 64 plans), scored by the steps the evader stays tracked, then by the steps
  *both* pursuers see it; the best plan (`team-field-time` itself if no plan does better) is
  played until the next decision.

So the oracle is never worse than `team-field-time` on the rollouts it sees (a rollout copies a
world's positions, not its velocities, which no scripted policy reads; the report counts the
rollouts that said `team-field-time` keeps the evader to the next decision while the play lost it). What it keeps is a
lower bound on the starts any team can keep against that evader (a richer search may keep more);
a start it loses was lost by every one of the 65 plans at every decision. Its decisions cost
``(1 + 64 * threatened) * horizon`` rollout steps per world (stated in the output); it is a
measuring instrument, not a policy (it reads the evader's policy).

With `--models` the same planner plans against evader *models* (scripted evaders, each plan
scored by its worst rollout over them) while the real evader is any other (`--evader`, learned
ones included): a model-predictive team that does not read its evader's policy, the legitimate
form of the oracle (its decisions cost `len(models)` times the oracle's rollouts).

    python scripts/team_oracle.py --setting pillars:2x1 --evader team-split --episodes 200 \\
        --out runs/team_oracle.jsonl --compare runs/team_goals.jsonl
    python scripts/team_oracle.py --out runs/team_oracle.jsonl --compare runs/team_goals.jsonl --report

The rows of `--compare` (`team_goals.py` on the same setting, episodes and horizon) give the
starts the coordinated and independent pairs keep; the report counts the starts the oracle keeps
beyond them.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

TEAM = "team-field-time"
MODELS = ("tangent", "to-corner", "team-split")
"""Scripted evaders that are deterministic, memoryless functions of the world state (what a
rollout copy of a world reproduces exactly)."""


def planner_name(row: dict) -> str:
    models = row["params"].get("models")
    return "oracle" if not models else "MPC vs " + "+".join(models)


def rollout_env(map_name: str, n: int, size: int, horizon: int):
    from vistrack.envs import BatchTrackingEnv

    env = BatchTrackingEnv(size, map=map_name, n_pursuers=n, autoreset=False, max_cycles=horizon)
    env.reset(seed=0)
    return env


def load(env, pos: np.ndarray) -> None:
    """Put the worlds of `env` at positions `pos` (env.num_envs, A, 2), step 0, in play: the
    rollout start (the env offers no restore; its state arrays are written here)."""
    env.reset(options={"reset_mask": np.ones(env.num_envs, dtype=bool)})
    env.pos[:] = pos
    env.vel[:] = 0.0
    env.los[:] = env._los(env.pos)


def rollout(env, pos: np.ndarray, evader: str, plans: np.ndarray | None, hold: int, horizon: int
            ) -> tuple[np.ndarray, np.ndarray]:
    """(survived steps, steps both see) of each rollout world started at `pos` (R, A, 2); the
    pursuers hold `plans` (R, n, 2) actions for `hold` steps (None: no plan), then play TEAM."""
    from vistrack.policies import make_batch

    load(env, pos)
    n = env.config.n_pursuers
    pols = {a: make_batch(TEAM if a.startswith("pursuer") else evader, a) for a in env.possible_agents}
    for p in pols.values():
        p.reset(seed=0)
    both = np.zeros(env.num_envs, dtype=np.int64)
    obs = env.reset(options={"reset_mask": np.zeros(env.num_envs, dtype=bool)})[0]
    for t in range(horizon):
        state = env.world_state()
        acts = {a: p.act(obs[a], state) for a, p in pols.items()}
        if plans is not None and t < hold:
            for i in range(n):
                acts[f"pursuer_{i}"] = np.where(state.done[:, None], 0.0, plans[:, i]).astype(np.float32)
        obs = env.step(acts)[0]
        both += ~env.done & env.los[:, n, :n].all(axis=1)
        if env.done.all():
            break
    escaped = env.world_state().escaped[:, 0]
    return np.where(escaped, env.steps, horizon), both


def headings(k: int) -> np.ndarray:
    a = 2 * np.pi * np.arange(k) / k
    return np.stack([np.cos(a), np.sin(a)], axis=1)


class Planner:
    """The decisions of the planning pair: rollouts of TEAM and of the joint plans against each
    evader model of `models`, a plan's score its worst over the models (one model, the evader
    itself: the oracle; several scripted models the real evader need not be: a model-predictive
    team that does not know its evader)."""

    def __init__(self, map_name: str, models: list[str], every: int, hold: int, horizon: int, k: int) -> None:
        self.map_name, self.models = map_name, list(models)
        self.every, self.hold, self.horizon = every, hold, horizon
        h = headings(k)
        joint = np.stack(np.meshgrid(np.arange(k), np.arange(k), indexing="ij"), axis=-1).reshape(-1, 2)
        self.plan_acts = h[joint].astype(np.float32)                   # (K, n, 2)
        self.envs: dict[int, object] = {}
        self.threatened = self.taken = self.steps = 0

    def _env(self, size: int):
        if size not in self.envs:
            if len(self.envs) > 4:
                self.envs.clear()
            self.envs[size] = rollout_env(self.map_name, 2, size, self.horizon)
        return self.envs[size]

    def _worst(self, pos: np.ndarray, plans: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """(survived, both) of rollouts from `pos`, each the worst over the models (by survival
        first, then both)."""
        got = [rollout(self._env(len(pos)), pos, m, plans, self.hold, self.horizon) for m in self.models]
        self.steps += len(pos) * self.horizon * len(self.models)
        score = np.min([s * (self.horizon + 1) + b for s, b in got], axis=0)
        return score // (self.horizon + 1), score % (self.horizon + 1)

    def decide(self, positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(plan, safe) of worlds at `positions` (L, A, 2): the joint plan index to hold (-1:
        TEAM) and whether TEAM's rollouts keep the evader to the next decision."""
        surv, _ = self._worst(positions, None)
        plan = np.full(len(positions), -1, dtype=np.int64)
        safe = surv >= self.every
        bad = np.flatnonzero(surv < self.horizon)
        self.threatened += len(bad)
        if len(bad):
            k = len(self.plan_acts)
            s2, b2 = self._worst(np.repeat(positions[bad], k, axis=0), np.tile(self.plan_acts, (len(bad), 1, 1)))
            score = (s2 * (self.horizon + 1) + b2).reshape(len(bad), k)
            best = np.argmax(score, axis=1)
            better = s2.reshape(len(bad), k)[np.arange(len(bad)), best] > surv[bad]   # TEAM's survival
            plan[bad[better]] = best[better]
            safe[bad[better]] = False
            self.taken += int(better.sum())
        return plan, safe


def play_oracle(map_name: str, evader: str, episodes: int, max_cycles: int, every: int, hold: int,
                horizon: int, k: int, models: list[str] | None = None) -> dict:
    """Per-start tracked time and escape of the planning pair (n = 2) against `evader`, planning
    against `models` (default: the evader itself, the oracle)."""
    import vistrack.baselines  # noqa: F401  (registers the learned evaders)
    from vistrack.envs import BatchTrackingEnv
    from vistrack.policies import make_batch

    env = BatchTrackingEnv(episodes, map=map_name, n_pursuers=2, autoreset=False, max_cycles=max_cycles)
    obs, _ = env.reset(seed=list(range(episodes)))
    pols = {a: make_batch(TEAM if a.startswith("pursuer") else evader, a) for a in env.possible_agents}
    for p in pols.values():
        p.reset(seed=list(range(episodes)))
    planner = Planner(map_name, models or [evader], every, hold, horizon, k)
    plan = np.full(episodes, -1, dtype=np.int64)                       # -1: play TEAM
    safe = np.zeros(episodes, dtype=bool)     # TEAM's rollouts kept the world to the next decision
    mismatch = 0
    tracked = np.zeros(episodes, dtype=np.int64)
    for t in tqdm(range(max_cycles), desc=f"planning pair, {map_name} vs {evader}", leave=False):
        state = env.world_state()
        if t % every == 0:
            mismatch += int((safe & state.done).sum())   # a rollout that did not predict the play
            live = np.flatnonzero(~state.done)
            plan[:], safe[:] = -1, False
            if len(live):
                plan[live], safe[live] = planner.decide(state.positions[live])
        acts = {a: p.act(obs[a], state) for a, p in pols.items()}
        mine = np.flatnonzero((plan >= 0) & (t % every < hold))
        for i in range(2):
            acts[f"pursuer_{i}"][mine] = planner.plan_acts[plan[mine], i]
        obs, rew, _, _, _ = env.step(acts)
        tracked += rew["evader_0"] < 0
        if env.done.all():
            break
    escaped = env.world_state().escaped[:, 0]
    return {"tracked": (tracked * env.config.dt).tolist(), "still": (~escaped).astype(float).tolist(),
            "threatened_decisions": planner.threatened, "plans_taken": planner.taken,
            "rollout_steps": int(planner.steps), "mismatches": mismatch}


def compare(row: dict, goals: list[dict]) -> list[str]:
    """How the planner's kept starts relate to those of the team_goals line-ups on the same starts."""
    kept = np.array(row["still"]) == 1
    out = []
    sets = {}
    for g in goals:
        if g["setting"] == row["setting"] and g["evader"] == row["evader"] and g["episodes"] == row["episodes"] \
                and g["horizon"] == row["horizon"]:
            sets[g["pursuers"]] = np.array(g["still"]) == 1
    team, indep = sets.get(TEAM), sets.get("field-time x2")
    line = f"| {row['setting']} | {planner_name(row)} | `{row['evader']}` | {kept.sum()} |"
    for s in (team, indep):
        line += f" {s.sum()} |" if s is not None else " |"
    if team is not None and indep is not None:
        union = team | indep
        line += f" {union.sum()} | {(kept & ~union).sum()} | {(~kept & union).sum()} |"
        for s in (team, indep):
            d = t_interval(list(100.0 * (kept.astype(float) - s)))
            line += f" {d[0]:+.1f} [{d[1]:+.1f}, {d[2]:+.1f}] |"
    else:
        line += " | | | | |"   # no team_goals rows for these starts
    out.append(line + f" {row['plans_taken']} / {row['threatened_decisions']} | {row.get('mismatches', 0)} "
                      f"| {row['rollout_steps'] / 1e6:.1f} M | {row['wall_s']:.0f} s (load {row.get('load', 0):.1f}) |")
    return out


def t_interval(values: list[float]) -> tuple[float, float, float]:
    from vistrack.baselines.evaluation.stats import t_interval as t

    return t(values)


def report(rows: list[dict], goals: list[dict]) -> str:
    out = ["| setting | planner | evader | starts kept by the planner | by `team-field-time` | by `field-time x2` "
           "| by either pair | by the planner only | by a pair, not the planner "
           "| planner minus `team-field-time` (points, paired) | planner minus `field-time x2` "
           "| plans taken / threatened decisions | rollouts that missed the play | rollout world-steps | wall |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        out += compare(r, goals)
    return "\n".join(out)


def main() -> None:
    from vistrack.baselines.layouts import setting_arg

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--setting", type=setting_arg, default="pillars:2x1", help="MAP:2x1 (the oracle plans two pursuers)")
    ap.add_argument("--evader", nargs="+", default=["team-split"],
                    help=f"the evaders played (the oracle: memoryless scripts, {', '.join(MODELS)})")
    ap.add_argument("--models", nargs="+", default=None, choices=MODELS,
                    help="plan against these evader models instead of the evader itself (then any evader)")
    ap.add_argument("--episodes", type=int, default=200)
    ap.add_argument("--max-cycles", type=int, default=600)
    ap.add_argument("--every", type=int, default=10, help="steps between decisions")
    ap.add_argument("--hold", type=int, default=10, help="steps a plan's headings are held")
    ap.add_argument("--horizon", type=int, default=60, help="rollout steps")
    ap.add_argument("--headings", type=int, default=8, help="headings per pursuer (plans: its square)")
    ap.add_argument("--out", type=Path, default=Path("runs/team_oracle.jsonl"))
    ap.add_argument("--compare", type=Path, default=Path("runs/team_goals.jsonl"))
    ap.add_argument("--report", action="store_true")
    args = ap.parse_args()
    map_name, nm = args.setting.split(":")
    if nm != "2x1":
        ap.error(f"--setting: the oracle plans 2 x 1 settings, got {args.setting!r}")
    if not 1 <= args.hold <= args.every or args.horizon < args.every:
        ap.error("--hold must lie in [1, --every] and --horizon must be >= --every")
    import vistrack.baselines  # noqa: F401  (registers the learned evaders)
    from vistrack.policies.registry import names

    for ev in args.evader:
        if ev not in names("evader"):
            ap.error(f"--evader: unknown evader policy {ev!r} (evaders: {', '.join(names('evader'))})")
        if args.models is None and ev not in MODELS:
            ap.error(f"--evader {ev}: the oracle rolls out the evader itself, so it must be one of "
                     f"{', '.join(MODELS)} (or give --models)")
    rows = [json.loads(x) for x in args.out.read_text().splitlines()] if args.out.exists() else []
    goals = [json.loads(x) for x in args.compare.read_text().splitlines()] if args.compare.exists() else []
    label = f"{map_name} 2x1"
    params = {"every": args.every, "hold": args.hold, "horizon": args.horizon, "headings": args.headings}
    if args.models:
        params["models"] = list(args.models)
    if not args.report:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        print(f"load average {os.getloadavg()[0]:.1f}", flush=True)
        for ev in args.evader:
            key = (label, ev, args.episodes, args.max_cycles * 0.05, params)
            if any((r["setting"], r["evader"], r["episodes"], r["horizon"], r["params"]) == key for r in rows):
                continue
            t0 = time.time()
            got = play_oracle(map_name, ev, args.episodes, args.max_cycles, args.every, args.hold,
                              args.horizon, args.headings, args.models)
            row = {"setting": label, "evader": ev, "episodes": args.episodes, "horizon": args.max_cycles * 0.05,
                   "params": params, "wall_s": round(time.time() - t0, 1), "load": round(os.getloadavg()[0], 1), **got}
            rows.append(row)
            with args.out.open("a") as f:
                f.write(json.dumps(row) + "\n")
            print(f"{label} {planner_name(row)} vs {ev}: still {100 * np.mean(got['still']):.1f}%, tracked "
                  f"{np.mean(got['tracked']):.2f} s ({row['wall_s']} s)", flush=True)
    print(report(rows, goals))


if __name__ == "__main__":
    main()
