"""Issue #14's goals, measured on the batch: does coordination pay, by how much, with 95% intervals.

Every matchup plays `--episodes` seeded episodes as one `BatchTrackingEnv` (``autoreset=False``,
one world per episode, seeds 0..N-1) with batched policies (`make_batch`), on the same starts for
every matchup of a setting (paired comparisons): the starts are those of the team setting's env,
and the one-pursuer line-up places pursuer_0 and the evaders at that setting's starts.

Line-ups per setting n x m:

* ``team-field-time`` / ``team-corner``: n coordinated pursuers (`vistrack.policies.team_pursuers`);
* ``field-time xn``: n independent `field-time` pursuers (each tracks its nearest evader still in play);
* ``field-time x1``: one `field-time` pursuer (2 x 1 settings only);
* ``team-mpc``: n model-predictive pursuers (`vistrack.policies.team_mpc`; n x 1 settings only).

Each row also records the CPU seconds its pursuers' `act` calls took and the world-decisions
they made (live worlds summed over the steps): the line-up's cost per team decision of one world.

Against every evader of `--evaders` (each evader of a setting plays it). `--first-seed F` plays seeds
F..F+N-1 instead: a matchup extended to more starts is a second row with the next seeds, and the
report pools a matchup's rows over their seeds (`--seeds LO:HI` reports only the rows inside
[LO, HI): a first look stays reportable after its extension); paired differences use the seeds
both sides played. Per episode: the tracked
time per evader (mean over its evaders), the time to the first loss (the horizon if none escaped)
and the fraction of evaders still tracked at the end; per matchup their means with Student-t 95%
intervals (`vistrack.baselines.evaluation.stats`). Rows stream to `--out` (JSON lines, one per
matchup); a matchup already there is skipped, so an interrupted run resumes.

    python scripts/team_goals.py --settings pillars:2x1 office:2x1 --episodes 200 --out runs/team_goals.jsonl
    python scripts/team_goals.py --out runs/team_goals.jsonl --report      # the tables only
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

EVADERS = ["tangent", "to-corner", "adversary", "team-split", "ppo-evader-team-field-time"]
"""Every evader of the worst case. The adversary plays `tangent` off the corner map
(`vistrack.policies.adversary`), measured all the same; a learned evader plays only the settings
whose layout it was trained on (`fits`)."""


def fits(evader: str, n: int, m: int) -> bool:
    """Whether `evader` can play an n x m setting: a shipped learned evader observes the layout of
    the team it was trained in (its sidecar's env n_pursuers / n_evaders); scripts play any."""
    from vistrack.baselines.sb3.shipped import MODELS_DIR

    side = MODELS_DIR / f"{evader}.json"
    if not side.exists():
        return True
    env = json.loads(side.read_text()).get("config", {}).get("env", {})
    return (int(env.get("n_pursuers", 1)), int(env.get("n_evaders", 1))) == (n, m)


def lineups(n: int, m: int) -> list[tuple[str, int, str]]:
    """(label, pursuers, policy) of the line-ups of an n x m setting."""
    out = [("team-field-time", n, "team-field-time"), ("team-corner", n, "team-corner"),
           (f"field-time x{n}", n, "field-time")]
    if m == 1 and n > 1:
        out.append(("field-time x1", 1, "field-time"))
        out.append(("team-mpc", n, "team-mpc"))
    return out


def batched(name: str, agent: str, m: int):
    from vistrack.policies import make_batch

    return make_batch(name, agent)


def play(map_name: str, n_play: int, n: int, m: int, pursuer: str, evader: str, episodes: int,
         max_cycles: int, bar: tqdm, first_seed: int = 0) -> dict[str, list[float]]:
    """Per-episode values of one matchup, seeds first_seed .. first_seed + episodes - 1 (see the
    module docstring)."""
    from vistrack.envs import BatchTrackingEnv

    kwargs = dict(map=map_name, n_evaders=m, max_cycles=max_cycles)
    seeds = list(range(first_seed, first_seed + episodes))
    env = BatchTrackingEnv(episodes, autoreset=False, n_pursuers=n_play, **kwargs)
    env.reset(seed=seeds)
    if n_play != n:  # the team setting's starts: pursuer_0 and the evaders where they start there
        ref = BatchTrackingEnv(episodes, n_pursuers=n, **kwargs)
        ref.reset(seed=seeds)
        start = ref.world_state().positions
        env.reset(options={"pursuer_0": start[:, 0], **{f"evader_{k}": start[:, n + k] for k in range(m)}})
    obs, _ = env.reset(options={"reset_mask": np.zeros(episodes, dtype=bool)})
    pols = {a: batched(pursuer if a.startswith("pursuer") else evader, a, m) for a in env.possible_agents}
    for p in pols.values():
        p.reset(seed=seeds)
    tracked = np.zeros((episodes, m), dtype=np.int64)
    state = env.world_state()
    cpu, decisions = 0.0, 0
    while not env.done.all():
        t0 = time.process_time()
        acts = {a: p.act(obs[a], state) for a, p in pols.items() if a.startswith("pursuer")}
        cpu += time.process_time() - t0
        decisions += int((~state.done).sum())
        acts.update({a: p.act(obs[a], state) for a, p in pols.items() if not a.startswith("pursuer")})
        obs, rew, _, _, _ = env.step(acts)
        for k in range(m):
            tracked[:, k] += rew[f"evader_{k}"] < 0
        state = env.world_state()
        bar.update(1)
    escaped = state.escaped
    dt, horizon = env.config.dt, max_cycles * env.config.dt
    times = tracked * dt
    first = np.where(escaped.any(axis=1), np.where(escaped, times, np.inf).min(axis=1), horizon)
    return {"tracked": times.mean(axis=1).tolist(), "first_loss": first.tolist(),
            "still": (~escaped).mean(axis=1).tolist(), "pursuer_cpu_s": round(cpu, 2), "decisions": decisions}


def interval(values: list[float]) -> tuple[float, float, float]:
    from vistrack.baselines.evaluation.stats import t_interval

    return t_interval(values)


def seed_range(row: dict) -> tuple[int, int]:
    """[first, last + 1) seeds of a stored row (rows before seed ranges played seeds 0..N-1)."""
    first = int(row.get("first_seed", 0))
    return first, first + int(row["episodes"])


def pooled(rows: list[dict], seeds: tuple[int, int] | None = None) -> list[dict]:
    """One row per (setting, line-up, evader, horizon): the per-episode values of its stored rows
    with seeds inside `seeds` ([lo, hi); None: all), in seed order (an extension of a matchup to
    more starts is a second row with the next seeds). Its "seeds" are the seeds played, episode by
    episode; a seed stored by two rows (a replay of the same start: deterministic) counts once, with
    the first row's values. CPU, decisions and wall time are the rows' sums."""
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        lo, hi = seed_range(r)
        if seeds is not None and not (seeds[0] <= lo and hi <= seeds[1]):
            continue
        groups.setdefault((r["setting"], r["pursuers"], r["evader"], r["horizon"]), []).append(r)
    out = []
    for got in groups.values():
        per: dict[int, tuple[float, float, float]] = {}
        for r in got:
            for i, seed in enumerate(range(*seed_range(r))):
                per.setdefault(seed, (r["tracked"][i], r["first_loss"][i], r["still"][i]))
        order = sorted(per)
        out.append({**got[0], "seeds": order, "episodes": len(order),
                    **{k: [per[x][j] for x in order] for j, k in enumerate(("tracked", "first_loss", "still"))},
                    "pursuer_cpu_s": sum(r.get("pursuer_cpu_s") or 0.0 for r in got),
                    "decisions": sum(r.get("decisions") or 0 for r in got),
                    "wall_s": sum(r.get("wall_s") or 0.0 for r in got)})
    return out


def seeds_label(seeds: list[int]) -> str:
    """"a..b" for consecutive seeds, else the runs of them."""
    runs: list[list[int]] = []
    for x in seeds:
        if runs and x == runs[-1][1] + 1:
            runs[-1][1] = x
        else:
            runs.append([x, x])
    return ", ".join(f"{a}..{b}" for a, b in runs)


def report(rows: list[dict], seeds: tuple[int, int] | None = None) -> str:
    """Markdown tables, one per setting: every matchup with its intervals, then the worst case
    over the evaders of each line-up (rows pooled over their seed ranges, `pooled`)."""
    rows = pooled(rows, seeds)
    out = []
    for setting in dict.fromkeys(r["setting"] for r in rows):
        sub = [r for r in rows if r["setting"] == setting]
        ranges = sorted({seeds_label(r["seeds"]) for r in sub})
        label = f"seeds {ranges[0]}" if len(ranges) == 1 else "seeds per matchup: " + "; ".join(ranges)
        out += [f"### {setting} ({sub[0]['episodes']} episodes per matchup, {label}, horizon {sub[0]['horizon']:.0f} s)", "",
                "| pursuers | evader | tracked per evader (s) | first loss (s) | still tracked at end |",
                "|---|---|---|---|---|"]
        for r in sub:
            t, f, s = (interval(r[k]) for k in ("tracked", "first_loss", "still"))
            out.append(f"| `{r['pursuers']}` | `{r['evader']}` | {t[0]:.2f} [{t[1]:.2f}, {t[2]:.2f}] "
                       f"| {f[0]:.2f} [{f[1]:.2f}, {f[2]:.2f}] | {100 * s[0]:.1f}% [{100 * s[1]:.1f}, {100 * s[2]:.1f}] |")
        cells = {"tracked": ("tracked per evader (s)", lambda x: f"{x[0]:.2f} [{x[1]:.2f}, {x[2]:.2f}]"),
                 "still": ("still tracked at end", lambda x: f"{100 * x[0]:.1f}% [{100 * x[1]:.1f}, {100 * x[2]:.1f}]")}
        for by, title in (("tracked", "Worst case over the evaders (by mean tracked time per evader):"),
                          ("still", "Worst case over the evaders by the fraction still tracked at the end "
                                    "(the 3 x 2 goal's measure):")):
            order = (by, "still" if by == "tracked" else "tracked")
            out += ["", title, "", f"| pursuers | worst evader | {cells[order[0]][0]} | {cells[order[1]][0]} |",
                    "|---|---|---|---|"]
            for lineup in dict.fromkeys(r["pursuers"] for r in sub):
                worst = min((r for r in sub if r["pursuers"] == lineup), key=lambda r: np.mean(r[by]))
                out.append(f"| `{lineup}` | `{worst['evader']}` | "
                           + " | ".join(cells[k][1](interval(worst[k])) for k in order) + " |")
        out += paired(sub)
        out += costs(sub)
        out.append("")
    return "\n".join(out)


def paired(sub: list[dict]) -> list[str]:
    """Coordinated minus independent pursuers (and `team-mpc` minus both), episode by episode
    (the same starts): mean differences with 95% t intervals, and the episodes only one of them
    kept to the end."""
    indep = next((r["pursuers"] for r in sub if r["pursuers"].startswith("field-time x")
                  and r["pursuers"] != "field-time x1"), None)
    out: list[str] = []
    for lineup, peer in (("team-field-time", indep), ("team-mpc", "team-field-time"), ("team-mpc", indep)):
        rows = [(r, next((x for x in sub if x["pursuers"] == peer and x["evader"] == r["evader"]), None))
                for r in sub if r["pursuers"] == lineup]
        rows = [(r, o) for r, o in rows if o is not None]
        if peer is None or not rows:
            continue
        out += ["", f"Paired, `{lineup}` minus `{peer}` (same starts):", "",
                f"| evader | tracked per evader (s) | still tracked at end (points) | kept by `{lineup}` only / by `{peer}` only |",
                "|---|---|---|---|"]
        for r, o in rows:
            r, o = common_starts(r, o)
            dt = interval(list(np.subtract(r["tracked"], o["tracked"])))
            ds = interval(list(100 * np.subtract(r["still"], o["still"])))
            a, b = np.array(r["still"]), np.array(o["still"])
            out.append(f"| `{r['evader']}` | {dt[0]:+.2f} [{dt[1]:+.2f}, {dt[2]:+.2f}] | {ds[0]:+.1f} [{ds[1]:+.1f}, {ds[2]:+.1f}] "
                       f"| {int(((a == 1) & (b < 1)).sum())} / {int(((a < 1) & (b == 1)).sum())} |")
    return out


def common_starts(r: dict, o: dict) -> tuple[dict, dict]:
    """Two pooled rows restricted to the seeds both played (the pairing of the same starts)."""
    both = sorted(set(r["seeds"]) & set(o["seeds"]))
    if both == r["seeds"] == o["seeds"]:
        return r, o

    def keep(x: dict) -> dict:
        at = {s: i for i, s in enumerate(x["seeds"])}
        return {**x, "seeds": both, **{k: [x[k][at[s]] for s in both] for k in ("tracked", "first_loss", "still")}}

    return keep(r), keep(o)


def costs(sub: list[dict]) -> list[str]:
    """Each line-up's pursuer CPU per team decision of one world (rows that recorded it), and
    its ratio to one `field-time` pursuer's decision measured in the same rows' runs."""
    got = [r for r in sub if r.get("decisions")]
    if not got:
        return []
    per = {}
    for r in got:
        per.setdefault(r["pursuers"], []).append(r["pursuer_cpu_s"] / r["decisions"])
    one = None
    for lab, vals in per.items():
        if lab.startswith("field-time x"):
            one = float(np.mean(vals)) / int(lab.rsplit("x", 1)[1])   # one field-time pursuer's decision
    out = ["", "Pursuer CPU per team decision of one world (mean over the matchups that recorded it; "
           "the runs' load in the text):", "", "| pursuers | matchups | CPU ms per world-decision | / one `field-time` decision |",
           "|---|---|---|---|"]
    for lab, vals in per.items():
        ratio = f"{np.mean(vals) / one:.1f}x" if one else ""
        out.append(f"| `{lab}` | {len(vals)} | {1e3 * np.mean(vals):.3f} | {ratio} |")
    return out


def main() -> None:
    from vistrack.baselines.layouts import setting_arg

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--settings", nargs="+", type=setting_arg, default=["pillars:2x1", "office:2x1", "pillars:3x2", "office:3x2"])
    ap.add_argument("--evaders", nargs="+", default=EVADERS)
    ap.add_argument("--pursuers", nargs="*", default=None, help="only these line-up labels")
    ap.add_argument("--episodes", type=int, default=200)
    ap.add_argument("--first-seed", type=int, default=0,
                    help="play seeds FIRST .. FIRST + episodes - 1 (an extension of a matchup to more starts)")
    ap.add_argument("--seeds", default=None, metavar="LO:HI",
                    help="with --report: only the rows whose seeds lie in [LO, HI) (e.g. a first look)")
    ap.add_argument("--max-cycles", type=int, default=600, help="steps per episode (600 x 0.05 s = 30 s)")
    ap.add_argument("--out", type=Path, default=Path("runs/team_goals.jsonl"))
    ap.add_argument("--report", action="store_true", help="print the tables of --out and stop")
    args = ap.parse_args()
    look = None
    if args.seeds is not None:
        lo, _, hi = args.seeds.partition(":")
        if not (lo.isdigit() and hi.isdigit() and int(lo) < int(hi)):
            ap.error(f"--seeds: expected LO:HI with 0 <= LO < HI, got {args.seeds!r}")
        look = (int(lo), int(hi))
    if args.first_seed < 0 or args.episodes < 2:
        ap.error(f"--first-seed must be >= 0 and --episodes >= 2, got {args.first_seed} and {args.episodes}")
    import vistrack.baselines  # noqa: F401  (registers the learned policies and model loader)
    from vistrack.policies.registry import names

    bad = [e for e in args.evaders if e not in names("evader")]
    if bad:
        ap.error(f"--evaders: unknown evader policy {bad[0]!r} (evaders: {', '.join(names('evader'))})")

    args.out.parent.mkdir(parents=True, exist_ok=True)
    rows = [json.loads(x) for x in args.out.read_text().splitlines()] if args.out.exists() else []
    done = {(r["setting"], r["pursuers"], r["evader"], seed_range(r), r["horizon"]) for r in rows}
    if not args.report:
        print(f"load average {os.getloadavg()[0]:.1f}", flush=True)
        for setting in args.settings:
            map_name, nm = setting.split(":")
            n, m = (int(x) for x in nm.split("x"))
            label = f"{map_name} {n}x{m}"
            for lab, n_play, pol in lineups(n, m):
                if args.pursuers and lab not in args.pursuers:
                    continue
                for ev in args.evaders:
                    horizon = args.max_cycles * 0.05
                    span = (args.first_seed, args.first_seed + args.episodes)
                    if (label, lab, ev, span, horizon) in done or not fits(ev, n_play, m):
                        continue
                    t0 = time.time()
                    with tqdm(total=args.max_cycles, desc=f"{label} {lab} vs {ev}", leave=False) as bar:
                        got = play(map_name, n_play, n, m, pol, ev, args.episodes, args.max_cycles, bar,
                                   args.first_seed)
                    row = {"setting": label, "pursuers": lab, "evader": ev, "episodes": args.episodes,
                           "first_seed": args.first_seed,
                           "horizon": horizon, "wall_s": round(time.time() - t0, 1),
                           "load": round(os.getloadavg()[0], 1), **got}
                    rows.append(row)
                    with args.out.open("a") as f:
                        f.write(json.dumps(row) + "\n")
                    print(f"{label} {lab} vs {ev}: tracked {np.mean(got['tracked']):.2f} s, still "
                          f"{100 * np.mean(got['still']):.1f}% ({row['wall_s']} s)", flush=True)
    print(report(rows, look))


if __name__ == "__main__":
    main()
