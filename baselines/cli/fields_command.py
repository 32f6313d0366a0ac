"""`vistrack fields`: the pursuit-field figures of the paper's §IV as PNGs.

Thin CLI over `vistrack.baselines.figures.pursuit_fields` (see it for what each figure shows).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, fields
from typing import Any

from vistrack.baselines.figures.pursuit_fields import FieldScene
from vistrack.envs.errors import InputError, check_out_dir
from vistrack.envs.params import magnitude_problem

HELP = "draw the pursuit-field quiver plots and the field-pursuer trajectory comparison as PNGs"
_SCENE: dict[str, Any] = {f.name: f.default for f in fields(FieldScene)}


@dataclass(frozen=True)
class Args:
    """Draw the pursuit-field figures (defaults: `FieldScene`'s)."""

    out: str = "docs/figures"
    """output folder"""
    map: str = _SCENE["map_name"]
    """built-in map"""
    evader: tuple[float, float] | None = None
    """X Y of the evader of the quiver plots (default: the scene's)"""
    pursuer: tuple[float, float] | None = None
    """X Y of the example pursuer and trajectory start (default: the scene's)"""
    ve: float = _SCENE["game"].v_e
    """evader speed in m/s (the scene's v_p is 1)"""
    arrows: int = _SCENE["arrows"]
    """quiver arrows per side"""
    only: str | None = None
    """comma-separated subset of: field_distance, field_time, field_trajectories"""


def run(args: Args) -> int:
    if not (math.isfinite(args.ve) and args.ve > 0):
        raise InputError(f"--ve must be a finite number > 0, got {args.ve:g}")
    if magnitude_problem(args.ve):
        raise InputError(f"--ve {magnitude_problem(args.ve)}")
    if args.arrows < 2:
        raise InputError(f"--arrows must be >= 2, got {args.arrows}")
    check_out_dir(args.out)
    from vistrack.baselines.figures.pursuit_fields import FIGURES, write_figures
    from vistrack.envs.maps import builtin_names

    if args.map not in builtin_names():
        raise InputError(f"--map: unknown built-in map {args.map!r}; choose from {', '.join(builtin_names())}")
    names = FIGURES if args.only is None else tuple(n.strip() for n in args.only.split(",") if n.strip())
    unknown = [n for n in names if n not in FIGURES]
    if unknown or not names:
        raise InputError(f"--only: unknown figure name(s) {unknown or [args.only]}; choose from {', '.join(FIGURES)}")
    scene = FieldScene(map_name=args.map, game=dataclasses.replace(_SCENE["game"], v_e=args.ve), arrows=args.arrows)
    from vistrack.envs.maps.validation import point_problem

    for flag, xy in (("--evader", args.evader), ("--pursuer", args.pursuer)):
        problem = None if xy is None else point_problem(scene.tracking_map(), xy)
        if problem:
            raise InputError(f"{flag} {problem}")
    if args.evader is not None:
        scene = dataclasses.replace(scene, evader=args.evader)
    if args.pursuer is not None:
        scene = dataclasses.replace(scene, pursuer=args.pursuer)
    for path in write_figures(scene, args.out, names):
        print(path)
    return 0

