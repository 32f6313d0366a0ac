"""`vistrack fields`: the pursuit-field figures of the paper's §IV as PNGs.

Thin CLI over `vistrack.baselines.figures.pursuit_fields` (see it for what each figure shows).
"""

from __future__ import annotations

import argparse
import math

HELP = "draw the pursuit-field quiver plots and the field-pursuer trajectory comparison as PNGs"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", default="docs/figures", help="output folder (default: %(default)s)")
    parser.add_argument("--map", default="pillars", help="built-in map (default: %(default)s)")
    parser.add_argument("--evader", type=float, nargs=2, metavar=("X", "Y"),
                        help="evader of the quiver plots (default: the scene's)")
    parser.add_argument("--pursuer", type=float, nargs=2, metavar=("X", "Y"),
                        help="example pursuer and trajectory start (default: the scene's)")
    parser.add_argument("--ve", type=float, default=0.8, help="evader speed, v_p = 1 (default: %(default)s)")
    parser.add_argument("--arrows", type=int, default=28, help="quiver arrows per side (default: %(default)s)")
    parser.add_argument("--only", metavar="NAME[,NAME]",
                        help="comma-separated subset of: field_distance, field_time, field_trajectories")


def run(args: argparse.Namespace) -> int:
    if not (math.isfinite(args.ve) and args.ve > 0):
        raise ValueError(f"--ve must be a finite number > 0, got {args.ve:g}")
    if args.arrows < 2:
        raise ValueError(f"--arrows must be >= 2, got {args.arrows}")
    from vistrack.baselines.figures.pursuit_fields import FIGURES, FieldScene, write_figures
    from vistrack.envs.maps import builtin_names

    if args.map not in builtin_names():
        raise ValueError(f"--map: unknown built-in map {args.map!r}; choose from {', '.join(builtin_names())}")
    names = FIGURES if args.only is None else tuple(n.strip() for n in args.only.split(",") if n.strip())
    unknown = [n for n in names if n not in FIGURES]
    if unknown or not names:
        raise ValueError(f"--only: unknown figure name(s) {unknown or [args.only]}; choose from {', '.join(FIGURES)}")
    scene = FieldScene(map_name=args.map, v_e=args.ve, arrows=args.arrows)
    if args.evader is not None:
        scene = _replace(scene, evader=tuple(args.evader))
    if args.pursuer is not None:
        scene = _replace(scene, pursuer=tuple(args.pursuer))
    for path in write_figures(scene, args.out, names):
        print(path)
    return 0


def _replace(scene, **kw):
    import dataclasses

    return dataclasses.replace(scene, **kw)
