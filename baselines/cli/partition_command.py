"""`vistrack partition`: the corner-game figures of the paper's §III as PNGs.

Thin CLI over `vistrack.baselines.figures.corner_partition` (see it for the figures and the frame:
obstacle wedge between polar angles -theta_o and 0, free space counter-clockwise from +x).
"""

from __future__ import annotations

import argparse
import math
import sys

HELP = "draw the corner-game figures (partitions, vector field, class 1/2 trajectories) as PNGs"



def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", default="docs/figures", help="output folder (default: %(default)s)")
    parser.add_argument("--wedge-deg", type=float, default=90.0,
                        help="obstacle angle theta_o in degrees, in (0, 180) (default: %(default)s)")
    parser.add_argument("--vp", type=float, default=1.0, help="pursuer speed bound (default: %(default)s)")
    parser.add_argument("--ve", type=float, default=0.8, help="evader speed bound (default: %(default)s)")
    parser.add_argument("--evader", type=float, nargs=2, metavar=("X", "Y"),
                        help="evader of the evader-based figures and examples (default: in U next to S*, "
                             "(0.4, 2.5) for the right angle)")
    parser.add_argument("--pursuer", type=float, nargs=2, metavar=("X", "Y"),
                        help="pursuer of the pursuer-based partition (default: in L, about (-2, -2.5) for the "
                             "right angle)")
    parser.add_argument("--class1-pursuer", type=float, nargs=2, metavar=("X", "Y"),
                        help="pursuer start of the class 1 example (default: searched on the grid)")
    parser.add_argument("--class2-pursuer", type=float, nargs=2, metavar=("X", "Y"),
                        help="pursuer start of the class 2 example (default: searched on the grid)")
    parser.add_argument("--extent", type=float, default=5.0,
                        help="half width of the square view around the corner (default: %(default)s)")
    parser.add_argument("--resolution", type=int, default=300,
                        help="grid cells per side of the partitions (default: %(default)s)")
    parser.add_argument("--only", metavar="NAME[,NAME]",
                        help="comma-separated subset of: evader_partition, strategy, vector_field, "
                             "pursuer_partition, class1, class2")


def _check(args: argparse.Namespace) -> None:
    """ValueError naming the flag, before anything is computed."""
    if not (math.isfinite(args.wedge_deg) and 0 < args.wedge_deg < 180):
        raise ValueError(f"--wedge-deg must be in (0, 180) (a convex corner), got {args.wedge_deg:g}")
    for flag, value in (("--vp", args.vp), ("--ve", args.ve), ("--extent", args.extent)):
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"{flag} must be a finite number > 0, got {value:g}")
    if args.resolution < 2:
        raise ValueError(f"--resolution must be >= 2, got {args.resolution}")


def run(args: argparse.Namespace) -> int:
    _check(args)
    from vistrack.baselines.figures.corner_figures import write_figures
    from vistrack.baselines.figures.corner_partition import FIGURES, CornerScene, default_players

    names = FIGURES if args.only is None else tuple(n.strip() for n in args.only.split(",") if n.strip())
    unknown = [n for n in names if n not in FIGURES]
    if unknown or not names:
        raise ValueError(f"--only: unknown figure name(s) {unknown or [args.only]}; choose from {', '.join(FIGURES)}")
    try:
        wedge = math.radians(args.wedge_deg)
        evader, pursuer = default_players(wedge)
        scene = CornerScene(wedge, args.vp, args.ve, tuple(args.evader or evader), tuple(args.pursuer or pursuer),
                            extent=args.extent, resolution=args.resolution)
        # Asked for by name, a missing example is an error; in the default set it is skipped.
        paths, skipped = write_figures(scene, args.out, names, class1_pursuer=args.class1_pursuer,
                                       class2_pursuer=args.class2_pursuer, skip_missing_examples=args.only is None)
    except ValueError as exc:  # name the flag, not the library argument
        msg = str(exc)
        for arg, flag in (("class1_pursuer", "--class1-pursuer"), ("class2_pursuer", "--class2-pursuer"),
                          ("evader", "--evader"), ("pursuer", "--pursuer"), ("extent", "--extent")):
            if msg.startswith(arg + " "):
                msg = flag + msg[len(arg):]
                break
        raise ValueError(msg) from exc
    for path in paths:
        print(path)
    for name, reason in skipped.items():
        print(f"vistrack partition: skipped corner_{name}.png: {reason}", file=sys.stderr)
    return 0


def main(argv: list[str] | None = None) -> int:
    """Same as `vistrack partition ...` (for scripts/partition.py)."""
    from vistrack.baselines.cli import main as cli_main

    return cli_main(["partition", *(sys.argv[1:] if argv is None else argv)])
