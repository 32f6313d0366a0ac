"""Learning curves of training recipes: train variants of one `vistrack train` run, then plot them.

    # train two variants against field-time on pillars, 4 minutes of learning each, 40 fixed
    # evaluation episodes every 16k decisions (the evaluation's own time does not count)
    python scripts/learning_curves.py run --pursuer field-time --map pillars --minutes 4 \\
        --variant base obs_sightline=false --variant sightline obs_sightline=true \\
        --out runs/curves/field-time
    # plot any run folders (a label each: LABEL=FOLDER) into one PNG, with reference lines
    python scripts/learning_curves.py plot runs/curves/field-time/base runs/curves/field-time/sightline \\
        --peer to-corner=0.63 --title "evader vs field-time, pillars" --out docs/figures/learning.png

A variant is a name and `TrainConfig` fields as KEY=VALUE (values parsed as JSON: ``n_envs=256``,
``hyper={"n_epochs": 5}``); each trains with `vistrack.baselines.sb3.train.train` into
``OUT/NAME`` (an existing finished folder is skipped, so an interrupted sweep resumes) and every
run evaluates on the same fixed seeds (`eval_seeds`, from 1,000,000). ``run`` ends by printing a
table (final escape rate with its 95% interval, decisions and env steps reached, learning seconds)
and writing ``OUT/curves.png``. torch runs with one thread.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

os.environ.setdefault("MPLBACKEND", "Agg")


def _variants(items: list[list[str]]) -> dict[str, dict[str, Any]]:
    from vistrack.baselines.options import parse_assignments

    out: dict[str, dict[str, Any]] = {}
    for item in items:
        name, *assignments = item
        if name in out or "=" in name:
            raise SystemExit(f"--variant: give each variant a new name first, got {name!r}")
        out[name] = parse_assignments(assignments, f"--variant {name}")
    return out


def run(args: argparse.Namespace) -> int:
    from vistrack.baselines.figures.learning_curves import curves_figure, read_curve
    from vistrack.baselines.sb3.train import TrainConfig

    out = Path(args.out)
    variants = _variants(args.variant or [["default"]])
    base = {"role": args.role, "against": tuple(args.pursuer), "map": args.map, "steps": args.steps,
            "seed": args.seed, "eval_every": args.eval_every, "eval_episodes": args.eval_episodes,
            "final_eval_episodes": 1, "checkpoint_every": 0,
            "starts": "finite" if args.map == "corner" else "env"}
    from pydantic import ValidationError

    from vistrack.envs.params import one_line

    configs = {}
    for name, fields in variants.items():  # every variant checked before any trains
        try:
            configs[name] = TrainConfig(**{**base, **fields, "name": name})
        except ValidationError as exc:
            print(f"error: {one_line(exc, f'--variant {name}: ')}", file=sys.stderr)
            return 2
        except (TypeError, ValueError) as exc:
            print(f"error: --variant {name}: {exc}", file=sys.stderr)
            return 2
    curves = []
    for name, config in configs.items():
        run_dir = out / name
        fields = variants[name]
        if not (run_dir / f"{name}.zip").is_file():
            print(f"[{name}] {json.dumps(fields)}", flush=True)
            # one process per variant: each pays the same one-off costs (numba compilation, imports)
            cmd = [sys.executable, __file__, "one", json.dumps(config.to_dict()), str(run_dir),
                   str(60.0 * args.minutes), *(["--no-progress"] if args.no_progress else [])]
            rc = subprocess.call(cmd)
            if rc:
                return rc
        curves.append(read_curve(run_dir, name))
    peers = [(p.partition("=")[0], float(p.partition("=")[2])) for p in args.peer]
    peers += _script_peers(config, args.peer_evader, out)
    fig = curves_figure(curves, out / "curves.png", args.title or f"{args.role} vs {','.join(args.pursuer)} "
                        f"on {args.map}", peers=peers)
    _table(curves)
    print(f"wrote {fig}")
    return 0


def _script_peers(config: Any, evaders: list[str], out: Path) -> list[tuple[str, float]]:
    """Escape rates of scripted evaders on the runs' own fixed evaluation seeds (cached in OUT/peers.json)."""
    if not evaders:
        return []
    from vistrack.baselines.evaluation.scoring import eval_seeds, evaluate
    from vistrack.baselines.sb3.adapters import live_env_kwargs
    from vistrack.baselines.sb3.train import env_kwargs, eval_starts
    from vistrack.policies.registry import make

    cache = out / "peers.json"
    known = json.loads(cache.read_text()) if cache.is_file() else {}
    live = live_env_kwargs(env_kwargs(config))
    seeds = eval_seeds(config.eval_episodes)
    starts = eval_starts(config, live, seeds)
    for name in evaders:
        key = f"{name}@{config.eval_episodes}"
        if key not in known:
            known[key] = evaluate(make(name, config.agent), list(config.against), live, seeds, starts)["win_rate"]
            cache.write_text(json.dumps(known, indent=2) + "\n")
        print(f"peer {name}: {100 * known[key]:.0f}% on the same {config.eval_episodes} evaluation seeds")
    return [(f"{n} (same seeds)", float(known[f"{n}@{config.eval_episodes}"])) for n in evaders]


def one(args: argparse.Namespace) -> int:
    """Train one variant (the subprocess of ``run``)."""
    from vistrack.baselines.sb3.train import TrainConfig, train

    run_dir = Path(args.run_dir)
    train(TrainConfig.from_dict(json.loads(args.config)), run_dir, resume=run_dir.exists(),
          progress=not args.no_progress, max_seconds=args.seconds)
    return 0


def _table(curves: list[Any]) -> None:
    print("| variant | final escape rate | 95% interval | env steps | learning s | eval episodes |")
    print("|---|---:|---|---:|---:|---:|")
    for c in curves:
        rate, lo, hi = c.final()
        print(f"| {c.label} | {100 * rate:.0f}% | [{100 * lo:.0f}, {100 * hi:.0f}] | {int(c.env_steps[-1]):,} "
              f"| {c.seconds[-1]:.0f} | {c.episodes} |")


def plot(args: argparse.Namespace) -> int:
    from vistrack.baselines.figures.learning_curves import curves_figure, read_curve

    curves = []
    for item in args.runs:
        label, sep, folder = item.partition("=")
        curves.append(read_curve(folder if sep else label, label if sep else None))
    peers = [(p.partition("=")[0], float(p.partition("=")[2])) for p in args.peer]
    if args.peer_evader:  # played on the first run's evaluation seeds (all runs of a figure share them)
        from vistrack.baselines.sb3.train import TrainConfig

        first = Path(args.runs[0].partition("=")[2] or args.runs[0])
        config = TrainConfig.from_dict(json.loads((first / "run.json").read_text())["config"])
        peers += _script_peers(config, args.peer_evader, first.parent)
    print(f"wrote {curves_figure(curves, args.out, args.title or 'learning curves', peers=peers)}")
    _table(curves)
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="train variants and plot their curves")
    r.add_argument("--role", default="evader", choices=("evader", "pursuer"))
    r.add_argument("--pursuer", nargs="+", required=True, metavar="NAME", help="the opponent(s)")
    r.add_argument("--map", default="pillars")
    r.add_argument("--minutes", type=float, default=4.0, help="learning budget per variant (evaluations aside)")
    r.add_argument("--steps", type=int, default=50_000_000, help="decision cap per variant")
    r.add_argument("--seed", type=int, default=0)
    r.add_argument("--eval-every", type=int, default=16_384)
    r.add_argument("--eval-episodes", type=int, default=40)
    r.add_argument("--variant", nargs="+", action="append", metavar=("NAME", "KEY=VALUE"))
    r.add_argument("--peer", action="append", default=[], metavar="NAME=RATE", help="a reference line")
    r.add_argument("--peer-evader", nargs="*", default=["to-corner", "tangent"], metavar="NAME",
                   help="scripted policies of the learner's role played on the same evaluation seeds, drawn as lines")
    r.add_argument("--title", default=None)
    r.add_argument("--out", default="runs/curves")
    r.add_argument("--no-progress", action="store_true")
    p = sub.add_parser("plot", help="plot run folders")
    p.add_argument("runs", nargs="+", metavar="[LABEL=]FOLDER")
    p.add_argument("--peer", action="append", default=[], metavar="NAME=RATE")
    p.add_argument("--peer-evader", nargs="*", default=[], metavar="NAME",
                   help="scripted policies played on the first run's evaluation seeds, drawn as lines")
    p.add_argument("--title", default=None)
    p.add_argument("--out", required=True)
    o = sub.add_parser("one", help=argparse.SUPPRESS)
    o.add_argument("config")
    o.add_argument("run_dir")
    o.add_argument("seconds", type=float)
    o.add_argument("--no-progress", action="store_true")
    args = parser.parse_args(argv)
    from vistrack.envs.errors import InputError

    try:
        return {"run": run, "plot": plot, "one": one}[args.command](args)
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
