"""`vistrack fields`: the pursuit-field figures of the paper's §IV as PNGs.

Thin CLI over `vistrack.baselines.figures.pursuit_fields` (see it for what each figure shows).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from vistrack.baselines.figures.pursuit_fields import FieldScene
from vistrack.envs.errors import InputError, check_out_dir
from vistrack.envs.params import magnitude_problem

HELP = "draw the pursuit-field quiver plots and the field-pursuer trajectory comparison as PNGs"
_SCENE: dict[str, Any] = {f.name: f.default for f in fields(FieldScene)}


@dataclass(frozen=True)
class Args:
    """Draw the pursuit-field figures (defaults: `FieldScene`'s)."""

    out: str | None = None
    """output folder (default: docs/figures for pillars, the docs' figures; runs/fields/MAP otherwise)"""
    map: str = _SCENE["map_name"]
    """built-in map name or a JSON map file"""
    evader: tuple[float, float] | None = None
    """X Y of the evader of the quiver plots (default: the map's scene, `FieldScene`)"""
    pursuer: tuple[float, float] | None = None
    """X Y of the example pursuer and trajectory start (default: the map's scene)"""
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
    from vistrack.baselines.figures.pursuit_fields import FIGURES, write_figures
    from vistrack.envs.maps import load_map
    from vistrack.envs.maps.validation import point_problem

    names = FIGURES if args.only is None else tuple(n.strip() for n in args.only.split(",") if n.strip())
    unknown = [n for n in names if n not in FIGURES]
    if unknown or not names:
        raise InputError(f"--only: unknown figure name(s) {unknown or [args.only]}; choose from {', '.join(FIGURES)}")
    try:
        tmap = load_map(args.map)
    except InputError as exc:
        raise InputError(f"--map: {exc}") from None
    out = args.out or ("docs/figures" if args.map == "pillars" else str(Path("runs", "fields", Path(args.map).stem)))
    check_out_dir(out)
    for name, xy in (("evader", args.evader), ("pursuer", args.pursuer)):
        problem = None if xy is None else point_problem(tmap, xy)
        if problem:
            raise InputError(f"--{name} {problem}")
    scene = FieldScene(map_name=args.map, game=dataclasses.replace(_SCENE["game"], v_e=args.ve), arrows=args.arrows,
                       evader=args.evader, pursuer=args.pursuer)
    for path in write_figures(scene, out, names):
        print(path)
    return 0

