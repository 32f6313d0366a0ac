"""The team layout a learned model was trained in: (n_pursuers, n_evaders), from its JSON sidecar.

A learned policy observes the layout of the game it was trained in (the other agents' blocks), so
a model trained as evader_0 of a 2 x 1 game cannot play 1 x 1, and back. Likewise a model trained
with other agent discs (`ppo-evader-corner-point`, radius 0.01 m: the corner game's point agents)
learned other clearances. Tournaments (`learned = true`) and the tests use this to play each
shipped model only where it fits. This
module reads the shipped sidecars itself (``sb3/models/*.json``) and imports no other part of
`vistrack.baselines`, so both `tournament` and `sb3` can use it without an import cycle.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

SHIPPED_DIR = Path(__file__).with_name("sb3") / "models"
"""Where the shipped models and their sidecars live (`vistrack.baselines.sb3.shipped.MODELS_DIR`)."""


def _trained_env(meta: dict[str, Any]) -> dict[str, Any]:
    """The env keyword arguments a model's sidecar `meta` says it was trained with."""
    return {**(meta.get("config", {}).get("env") or {}), **(meta.get("env_kwargs") or {})}


def team_layout(meta: dict[str, Any]) -> tuple[int, int]:
    """(n_pursuers, n_evaders) of the game a model's sidecar `meta` says it was trained in (1 x 1
    when the sidecar names none, as every model before teams)."""
    env = _trained_env(meta)
    return int(env.get("n_pursuers", 1)), int(env.get("n_evaders", 1))


def trained_radius(meta: dict[str, Any]) -> float | None:
    """The agents' disc radius (m) a model's sidecar `meta` says it was trained with (None: not said)."""
    r = _trained_env(meta).get("radius")
    return None if r is None else float(r)


def _shipped_metas() -> dict[str, dict[str, Any]]:
    """Shipped model name -> its sidecar (models with a ``.zip`` beside their sidecar)."""
    return {side.stem: json.loads(side.read_text()) for side in sorted(SHIPPED_DIR.glob("*.json"))
            if side.with_suffix(".zip").is_file()}


def shipped_layouts() -> dict[str, tuple[int, int]]:
    """Shipped model name -> `team_layout`."""
    return {name: team_layout(meta) for name, meta in _shipped_metas().items()}


def shipped_radii() -> dict[str, float]:
    """Shipped model name -> `trained_radius` (models whose sidecar records one)."""
    return {name: r for name, meta in _shipped_metas().items() if (r := trained_radius(meta)) is not None}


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
