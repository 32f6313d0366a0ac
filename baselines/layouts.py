"""The team layout a learned model was trained in: (n_pursuers, n_evaders), from its JSON sidecar.

A learned policy observes the layout of the game it was trained in (the other agents' blocks), so
a model trained as evader_0 of a 2 x 1 game cannot play 1 x 1, and back. Tournaments
(`learned = true`) and the tests use this to play each shipped model only where it fits. This
module reads the shipped sidecars itself (``sb3/models/*.json``) and imports no other part of
`vistrack.baselines`, so both `tournament` and `sb3` can use it without an import cycle.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

SHIPPED_DIR = Path(__file__).with_name("sb3") / "models"
"""Where the shipped models and their sidecars live (`vistrack.baselines.sb3.shipped.MODELS_DIR`)."""


def team_layout(meta: dict[str, Any]) -> tuple[int, int]:
    """(n_pursuers, n_evaders) of the game a model's sidecar `meta` says it was trained in (1 x 1
    when the sidecar names none, as every model before teams)."""
    env = {**(meta.get("config", {}).get("env") or {}), **(meta.get("env_kwargs") or {})}
    return int(env.get("n_pursuers", 1)), int(env.get("n_evaders", 1))


def shipped_layouts() -> dict[str, tuple[int, int]]:
    """Shipped model name -> `team_layout` (models with a ``.zip`` beside their sidecar)."""
    out = {}
    for side in sorted(SHIPPED_DIR.glob("*.json")):
        if side.with_suffix(".zip").is_file():
            out[side.stem] = team_layout(json.loads(side.read_text()))
    return out


def setting_arg(text: str) -> str:
    """argparse type of a ``MAP:NxM`` team setting (a built-in map, n >= 1 pursuers, m >= 1
    evaders), as the team scripts take it: a bad one is a one-line usage error naming it."""
    import argparse

    from vistrack.envs.maps.catalog import BUILTIN_MAPS

    map_name, _, nm = text.partition(":")
    n, _, m = nm.partition("x")
    if map_name not in BUILTIN_MAPS:
        raise argparse.ArgumentTypeError(f"setting {text!r}: unknown map {map_name!r} (built-in maps: "
                                         f"{', '.join(sorted(BUILTIN_MAPS))})")
    if not (n.isdigit() and m.isdigit() and int(n) >= 1 and int(m) >= 1):
        raise argparse.ArgumentTypeError(f"setting {text!r}: expected MAP:NxM with N, M >= 1 (e.g. pillars:2x1)")
    return text
