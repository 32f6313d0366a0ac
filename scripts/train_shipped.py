"""Retrain every shipped learned model with `vistrack train` and copy it into the package.

    .venv/bin/python scripts/train_shipped.py                  # all of them, into baselines/sb3/models/
    .venv/bin/python scripts/train_shipped.py --only ppo-evader-corner --no-export

Each model is trained by exactly the `vistrack train` command that `ShippedSpec.argv`
prints (its run folder goes to ``--out/NAME``), so the shipped zips are reproducible from
their specs in `vistrack.baselines.sb3.shipped.SHIPPED` (same seed, same machine type and
library versions give the same weights; see the sidecars for the versions used). With
``--keep-better`` a retrained model replaces the shipped one only if it wins more of the same
held-out episodes (the final evaluation's: 200 seeds from 2,000,000): both are played there and
printed side by side. A corner-map evader is compared on #12's corner goal instead
(`scripts/corner_goal.py`: the 300 finite-T* stress starts against the corner pursuer, at the radius
the model was trained at: 0.01 m for `ppo-evader-corner-point`): it replaces the shipped one only if it
is no worse on any of the goal's measures (escapes, median escape/T*, violations) and better on at
least one (`corner_goal.better_on_goal`). The pursuer
of `POPULATION_SHIPPED` is the final generation of the `vistrack population` command that
`PopulationSpec.argv` prints (a wall-time budget per model: the same recipe, not the same
weights, on a machine with another load).
"""

from __future__ import annotations

import argparse
import shlex
import shutil
import sys
from pathlib import Path
from typing import Any

from vistrack.baselines.cli import main as vistrack_main
from vistrack.baselines.sb3.shipped import (
    MODELS_DIR,
    POPULATION_SHIPPED,
    SHIPPED,
    ShippedSpec,
    annotate_population_model,
    export_model,
)


def held_out_score(model: Path) -> dict[str, Any]:
    """`model` against its training opponents on the final evaluation's held-out episodes
    (`vistrack.baselines.sb3.train`: 200 seeds from 2,000,000, the run's kind of starts)."""
    from vistrack.baselines.evaluation.scoring import eval_seeds, evaluate
    from vistrack.baselines.sb3.adapters import live_env_kwargs, load_policy, read_sidecar
    from vistrack.baselines.sb3.train import TrainConfig, eval_starts

    meta = read_sidecar(model)
    config = TrainConfig.from_dict(meta["config"])
    live = live_env_kwargs(meta["env_kwargs"])
    seeds = eval_seeds(200, base=2_000_000)
    return evaluate(load_policy(model, meta["agent"]), meta["opponents"], live, seeds, eval_starts(config, live, seeds))


def _beats_on_corner_goal(new: Path, shipped: Path) -> bool:
    """Whether `new` beats `shipped` on #12's corner goal (`scripts/corner_goal.py`; printed side by
    side), both played at the radius the retrained model was trained at (the point-setting model:
    0.01 m, the others the game's 0.1 m)."""
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import corner_goal

    from vistrack.baselines.layouts import trained_radius
    from vistrack.baselines.sb3.adapters import read_sidecar
    from vistrack.envs.params import GameParams

    radius = trained_radius(read_sidecar(new)) or GameParams().radius  # the sidecar's, else the game's
    rows = [corner_goal.measure(str(path), progress=False, radius=radius) for path in (new, shipped)]
    rows[0]["evader"], rows[1]["evader"] = f"retrained {shipped.stem}", f"shipped {shipped.stem}"
    print(corner_goal.table(rows), flush=True)
    return corner_goal.better_on_goal(rows[0], rows[1])


def _beats_shipped(new: Path, shipped: Path, spec: ShippedSpec) -> bool:
    """Whether `new` wins more held-out episodes than `shipped` (printed side by side), or for a
    corner-map evader beats it on the corner goal; True if none is shipped."""
    if not shipped.is_file():
        return True
    if spec.map == "corner" and spec.role == "evader":
        return _beats_on_corner_goal(new, shipped)
    scores = {label: held_out_score(path) for label, path in (("retrained", new), ("shipped", shipped))}
    for label, score in scores.items():
        parts = ", ".join(f"{o}: {s['wins']}/{s['episodes']} ({100 * s['win_rate']:.1f}%, "
                          f"[{100 * s['win_rate_ci'][0]:.0f}, {100 * s['win_rate_ci'][1]:.0f}])"
                          for o, s in score["opponents"].items())
        print(f"{label} {shipped.stem} on the same 200 held-out episodes: {parts}", flush=True)
    return scores["retrained"]["win_rate"] > scores["shipped"]["win_rate"]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="runs/shipped", help="parent folder of the run folders")
    parser.add_argument("--only", nargs="+", default=None, metavar="NAME", help="train only these models")
    parser.add_argument("--no-export", action="store_true", help="do not copy the models into the package")
    parser.add_argument("--fresh", action="store_true", help="delete existing run folders first")
    parser.add_argument("--keep-better", action="store_true",
                        help="export a retrained model only if it beats the shipped one on the same held-out episodes")
    args = parser.parse_args(argv)
    names = [s.name for s in (*SHIPPED, *POPULATION_SHIPPED)]
    unknown = sorted(set(args.only or []) - set(names))
    if unknown:
        parser.error(f"unknown model(s) {unknown}; shipped models: {names}")
    for spec in SHIPPED:
        if args.only and spec.name not in args.only:
            continue
        run_dir = Path(args.out) / spec.name
        if args.fresh and run_dir.exists():
            shutil.rmtree(run_dir)
        argv_train = spec.argv(run_dir) + (["--resume"] if run_dir.exists() else [])
        print("vistrack train " + shlex.join(argv_train), flush=True)
        rc = vistrack_main(["train", *argv_train])
        if rc != 0:
            return rc
        new_model = run_dir / f"{spec.name}.zip"
        if args.keep_better and not _beats_shipped(new_model, MODELS_DIR / f"{spec.name}.zip", spec):
            print(f"kept the shipped {spec.name}", flush=True)
        elif not args.no_export:
            dest = export_model(new_model, MODELS_DIR)
            print(f"exported {dest}", flush=True)
    for pop in POPULATION_SHIPPED:
        if args.only and pop.name not in args.only:
            continue
        run_dir = Path(args.out) / pop.name
        if args.fresh and run_dir.exists():
            shutil.rmtree(run_dir)
        argv_pop = pop.argv(run_dir) + (["--resume"] if run_dir.exists() else [])
        print("vistrack population " + shlex.join(argv_pop), flush=True)
        rc = vistrack_main(["population", *argv_pop])
        if rc != 0:
            return rc
        if not args.no_export:
            dest = export_model(pop.model(run_dir), MODELS_DIR, pop.name)
            annotate_population_model(dest, run_dir)
            print(f"exported {dest}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
