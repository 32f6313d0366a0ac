"""`vistrack partition`: the corner-game figures of the paper's §III as PNGs.

Thin CLI over `vistrack.baselines.figures.corner_partition` (see it for the figures and the frame:
obstacle wedge between polar angles -theta_o and 0, free space counter-clockwise from +x).
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, fields
from typing import Annotated, Any

import tyro

from vistrack.baselines.figures.corner_partition import CornerScene
from vistrack.envs.errors import InputError, check_out_dir
from vistrack.envs.maps import CORNER_WEDGE_DEG
from vistrack.envs.params import GameParams, magnitude_problem

HELP = "draw the corner-game figures (partitions, vector field, class 1/2 trajectories) as PNGs"
_SCENE: dict[str, Any] = {f.name: f.default for f in fields(CornerScene)}
_GAME = GameParams()
XY = tuple[float, float] | None


@dataclass(frozen=True)
class Args:
    """Draw the corner-game figures (defaults: the game's speeds, `CornerScene`'s view)."""

    out: str = "docs/figures"
    """output folder"""
    wedge_deg: float = CORNER_WEDGE_DEG
    """obstacle angle theta_o in degrees, in (0, 180)"""
    vp: Annotated[float, tyro.conf.arg(aliases=("--v-p",))] = _GAME.v_p
    """pursuer speed bound in m/s"""
    ve: Annotated[float, tyro.conf.arg(aliases=("--v-e",))] = _GAME.v_e
    """evader speed bound in m/s"""
    evader: XY = None
    """X Y of the evader of the evader-based figures and examples (default: in U next to S*, (0.4, 2.5) for the right angle)"""
    pursuer: XY = None
    """X Y of the pursuer of the pursuer-based partition (default: in L, about (-2, -2.5) for the right angle)"""
    class1_pursuer: XY = None
    """X Y of the pursuer start of the class 1 example (default: searched on the grid)"""
    class2_pursuer: XY = None
    """X Y of the pursuer start of the class 2 example (default: searched on the grid)"""
    extent: float = _SCENE["extent"]
    """half width of the square view around the corner"""
    resolution: int = _SCENE["resolution"]
    """grid cells per side of the partitions"""
    only: str | None = None
    """comma-separated subset of: evader_partition, strategy, vector_field, pursuer_partition, class1, class2"""


def _check(args: Args) -> None:
    """ValueError naming the flag, before anything is computed."""
    if not (math.isfinite(args.wedge_deg) and 0 < args.wedge_deg < 180):
        raise InputError(f"--wedge-deg must be in (0, 180) (a convex corner), got {args.wedge_deg:g}")
    for flag, value in (("--vp", args.vp), ("--ve", args.ve), ("--extent", args.extent)):
        if not (math.isfinite(value) and value > 0):
            raise InputError(f"{flag} must be a finite number > 0, got {value:g}")
        problem = magnitude_problem(value)  # the arithmetic's domain (vistrack.envs.params.MAX_MAGNITUDE)
        if problem:
            raise InputError(f"{flag} {problem}")
    if args.resolution < 2:
        raise InputError(f"--resolution must be >= 2, got {args.resolution}")
    check_out_dir(args.out)


def run(args: Args) -> int:
    _check(args)
    from vistrack.baselines.figures.corner_figures import write_figures
    from vistrack.baselines.figures.corner_partition import FIGURES, default_players

    names = FIGURES if args.only is None else tuple(n.strip() for n in args.only.split(",") if n.strip())
    unknown = [n for n in names if n not in FIGURES]
    if unknown or not names:
        raise InputError(f"--only: unknown figure name(s) {unknown or [args.only]}; choose from {', '.join(FIGURES)}")
    try:
        wedge = math.radians(args.wedge_deg)
        evader, pursuer = default_players(wedge)
        scene = CornerScene(wedge, args.vp, args.ve, args.evader or evader, args.pursuer or pursuer,
                            extent=args.extent, resolution=args.resolution)
        # Asked for by name, a missing example is an error; in the default set it is skipped.
        paths, skipped = write_figures(scene, args.out, names, class1_pursuer=args.class1_pursuer,
                                       class2_pursuer=args.class2_pursuer, skip_missing_examples=args.only is None)
    except InputError as exc:  # name the flag, not the library argument
        msg = str(exc)
        for arg, flag in (("class1_pursuer", "--class1-pursuer"), ("class2_pursuer", "--class2-pursuer"),
                          ("evader", "--evader"), ("pursuer", "--pursuer"), ("extent", "--extent")):
            if msg.startswith(arg + " "):
                msg = flag + msg[len(arg):]
                break
        raise InputError(msg) from exc
    for path in paths:
        print(path)
    for name, reason in skipped.items():
        print(f"vistrack partition: skipped corner_{name}.png: {reason}", file=sys.stderr)
    return 0


def main(argv: list[str] | None = None) -> int:
    """Same as `vistrack partition ...` (for scripts/partition.py)."""
    from vistrack.baselines.cli import main as cli_main

    return cli_main(["partition", *(sys.argv[1:] if argv is None else argv)])
