"""Learning curves of learned pursuers: the worst case over an evader pool against env steps and wall time.

    # train variants of the population's pursuer recipe against a pool (learned evaders as model
    # paths), 4 minutes of learning each, 40 fixed evaluation episodes per evader every 16k decisions
    python scripts/pursuer_curves.py run --map pillars --minutes 4 \\
        --against tangent to-corner waypoints gen-1/evader-0/ppo-evader-gen1-0.zip \\
        --variant base --variant n16 'hyper={"n_steps": 16}' \\
        --variant bc-field-time 'hyper={"n_steps": 16}' warm_start=field-time --out runs/pcurves
    # plot run folders (LABEL=FOLDER) with fixed pursuers played on the same seeds as reference lines
    python scripts/pursuer_curves.py plot base=runs/pcurves/base n16=runs/pcurves/n16 \\
        --peers corner field-distance field-time ppo-pursuer-population --out docs/figures/pursuer_curves.png

``run`` trains each variant with `scripts/learning_curves.py` (``run --role pursuer``: one process
per variant, resumable, every variant evaluated on the same fixed seeds, 1,000,000 on), its fields
on top of the population's pursuer recipe (`PURSUER_RECIPE`: paid 3 per m of closing in, no
clearance shaping, [64, 64], initial action std 0.5; a variant's ``hyper`` is merged into the
recipe's). The worst case of an evaluation is the matchup of least mean tracking time over the
pool, with its 95% Student-t interval. ``plot`` also plays each peer pursuer against the same pool
on the same seeds (cached in the first run's parent folder, ``peers.json``) and prints a table.
torch runs with one thread.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import Any

os.environ.setdefault("MPLBACKEND", "Agg")
HERE = Path(__file__).resolve().parent


def _recipe_fields(fields: list[str]) -> list[str]:
    """A variant's KEY=VALUE list on top of `PURSUER_RECIPE` (its hyper merged into the recipe's)."""
    from vistrack.baselines.options import parse_assignments
    from vistrack.baselines.sb3.population_config import PURSUER_RECIPE

    given = parse_assignments(fields, "--variant")
    merged = {k: v for k, v in PURSUER_RECIPE.items() if k != "hyper"}
    merged.update({k: v for k, v in given.items() if k != "hyper"})
    merged["hyper"] = {**PURSUER_RECIPE["hyper"], **given.get("hyper", {})}
    return [f"{k}={json.dumps(v)}" for k, v in merged.items()]


def run(args: argparse.Namespace) -> int:
    sys.path.insert(0, str(HERE))
    import learning_curves

    argv = ["run", "--role", "pursuer", "--pursuer", *args.against, "--map", args.map, "--minutes", str(args.minutes),
            "--seed", str(args.seed), "--eval-every", str(args.eval_every), "--eval-episodes", str(args.eval_episodes),
            "--out", args.out, "--peer-evader", *(["--no-progress"] if args.no_progress else [])]
    for name, *fields in args.variant or [["base"]]:
        argv += ["--variant", name, *_recipe_fields(fields)]
    return int(learning_curves.main(argv))


def read_worst(run_dir: Path, label: str) -> dict[str, Any]:
    """The worst case over the pool at each evaluation of one run folder (see the module docstring)."""
    from vistrack.envs.errors import InputError

    log, cfg = run_dir / "eval.jsonl", run_dir / "run.json"
    if not log.is_file() or not cfg.is_file():
        raise InputError(f"{str(run_dir)!r} is not a training run with periodic evaluations (run.json, eval.jsonl)")
    repeat = int(json.loads(cfg.read_text())["config"].get("action_repeat", 1))
    warm = run_dir / "warm_start.json"
    offset = int(json.loads(warm.read_text())["decisions"]) * repeat if warm.is_file() else 0
    rows = sorted((json.loads(x) for x in log.read_text().splitlines() if x.strip()), key=lambda r: r["step"])
    out: dict[str, Any] = {"label": label, "env_steps": [], "seconds": [], "worst": [], "lo": [], "hi": [], "by": []}
    for r in rows:
        name, s = min(r["opponents"].items(), key=lambda kv: kv[1]["tracking_time"])
        out["env_steps"].append(offset + int(r["step"]) * repeat)
        out["seconds"].append(float(r["train_seconds"]))
        out["worst"].append(float(s["tracking_time"]))
        out["lo"].append(float(s["tracking_time_ci"][0]))
        out["hi"].append(float(s["tracking_time_ci"][1]))
        out["by"].append(Path(name).stem)
    out["load"] = [float(r.get("load", float("nan"))) for r in rows]
    return out


def peer_worst(first_run: Path, names: list[str]) -> list[dict[str, Any]]:
    """Each peer pursuer's worst case over the first run's pool on its evaluation seeds (cached)."""
    from vistrack.baselines.evaluation.scoring import eval_seeds, evaluate
    from vistrack.baselines.sb3.adapters import live_env_kwargs
    from vistrack.baselines.sb3.train import TrainConfig, env_kwargs, eval_starts
    from vistrack.policies.registry import make

    config = TrainConfig.from_dict(json.loads((first_run / "run.json").read_text())["config"])
    cache = first_run.parent / "peers.json"
    known = json.loads(cache.read_text()) if cache.is_file() else {}
    live = live_env_kwargs(env_kwargs(config))
    seeds = eval_seeds(config.eval_episodes)
    starts = eval_starts(config, live, seeds)
    peers = []
    for name in names:
        key = f"{name}@{config.eval_episodes}"
        if key not in known:
            result = evaluate(make(name, config.agent), list(config.against), live, seeds, starts, learned_batch=True)
            known[key] = result["opponents"]
            cache.write_text(json.dumps(known, indent=2) + "\n")
        opp, s = min(known[key].items(), key=lambda kv: kv[1]["tracking_time"])
        peers.append({"label": name, "worst": s["tracking_time"], "lo": s["tracking_time_ci"][0],
                      "hi": s["tracking_time_ci"][1], "by": Path(opp).stem})
    return peers


def plot(args: argparse.Namespace) -> int:
    import torch

    from vistrack.baselines.figures.population_plots import pursuer_curves_figure

    torch.set_num_threads(1)
    import vistrack.baselines  # noqa: F401  (registers the shipped learned policies)

    curves = []
    for item in args.runs:
        label, sep, folder = item.rpartition("=")  # a label may hold "=", a folder may not
        curves.append(read_worst(Path(folder), label if sep else Path(folder).name))
    first = Path(args.runs[0].rpartition("=")[2])
    peers = peer_worst(first, args.peers)
    print("| pursuer | worst case at the end (s) [95% t] | by | env steps | learning s | load (1-min avg) |")
    print("|---|---|---|---:|---:|---|")
    for c in curves:
        print(f"| {c['label']} | {c['worst'][-1]:.2f} [{c['lo'][-1]:.2f}, {c['hi'][-1]:.2f}] | {c['by'][-1]} | "
              f"{c['env_steps'][-1]:,} | {c['seconds'][-1]:.0f} | {min(c['load']):.1f}-{max(c['load']):.1f} |")
    for p in peers:
        print(f"| {p['label']} (peer, same seeds) | {p['worst']:.2f} [{p['lo']:.2f}, {p['hi']:.2f}] | {p['by']} | | | |")
    print(f"wrote {pursuer_curves_figure(curves, peers, Path(args.out), args.title)}")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="train variants of the pursuer recipe (scripts/learning_curves.py)")
    r.add_argument("--against", nargs="+", required=True, metavar="NAME", help="the evader pool")
    r.add_argument("--map", default="pillars")
    r.add_argument("--minutes", type=float, default=4.0, help="learning budget per variant (evaluations aside)")
    r.add_argument("--seed", type=int, default=0)
    r.add_argument("--eval-every", type=int, default=16_384)
    r.add_argument("--eval-episodes", type=int, default=40)
    r.add_argument("--variant", nargs="+", action="append", metavar=("NAME", "KEY=VALUE"))
    r.add_argument("--out", default="runs/pursuer-curves")
    r.add_argument("--no-progress", action="store_true")
    p = sub.add_parser("plot", help="plot run folders with peer pursuers on the same seeds")
    p.add_argument("runs", nargs="+", metavar="[LABEL=]FOLDER")
    p.add_argument("--peers", nargs="*", default=["corner", "field-distance", "field-time"], metavar="NAME")
    p.add_argument("--title", default="learned pursuer: worst case over the evader pool")
    p.add_argument("--out", required=True)
    args = parser.parse_args(argv)
    from vistrack.envs.errors import InputError

    try:
        return {"run": run, "plot": plot}[args.command](args)
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
