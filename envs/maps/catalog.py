"""Maps by name: the built-in registry and `load_map`, the one way the env gets its map.

`load_map(source, **map_params)` takes a built-in name with that map's parameters (checked
against the builder's signature), a path to a JSON map file, or a ready `TrackingMap`.
"""

from __future__ import annotations

import inspect
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

from vistrack.envs.errors import InputError
from vistrack.envs.maps.builtins import corner_map, office_map, pillars_map, random_map
from vistrack.envs.maps.io import load_map_file
from vistrack.envs.maps.validation import validate_map
from vistrack.envs.state import TrackingMap

MapSource = str | os.PathLike | TrackingMap
"""What names a map: a built-in name, a JSON file path, or a `TrackingMap`."""

BUILTIN_MAPS: dict[str, Callable[..., TrackingMap]] = {
    "corner": corner_map, "pillars": pillars_map, "office": office_map, "random": random_map,
}


def builtin_names() -> list[str]:
    return sorted(BUILTIN_MAPS)



def map_defaults(name: str) -> dict[str, Any]:
    """The parameters a built-in map takes, with their defaults (e.g. ``{"wedge_angle": pi/2}``)."""
    if name not in BUILTIN_MAPS:
        raise InputError(f"unknown built-in map {name!r}: use one of {builtin_names()}")
    return {p.name: p.default for p in inspect.signature(BUILTIN_MAPS[name]).parameters.values()}



def map_source(spec: MapSource, tmap: TrackingMap | None = None) -> str:
    """How errors name a map: ``map file 'path'`` for a file, else ``map 'name'``."""
    if isinstance(spec, str) and spec in BUILTIN_MAPS:
        return f"map {spec!r}"
    if isinstance(spec, str | os.PathLike):
        return f"map file {str(Path(spec))!r}"
    return f"map {(tmap or spec).name!r}" if isinstance(tmap or spec, TrackingMap) else "map"


def load_map(spec: MapSource, **params: Any) -> TrackingMap:
    """A map from a built-in name (with its params), a JSON file path, or a `TrackingMap`.

    Raises:
        InputError: unknown name, params a map does not take or out of range, or a bad file.
    """
    if isinstance(spec, TrackingMap):
        if params:
            raise InputError(f"map params {sorted(params)} cannot apply to a ready TrackingMap")
        return validate_map(spec.name, spec.obstacles, spec.bounds, spec.spawn, spec.params,
                            source=f"map {spec.name!r}")
    if isinstance(spec, str) and spec in BUILTIN_MAPS:
        builder = BUILTIN_MAPS[spec]
        valid = list(inspect.signature(builder).parameters)
        unknown = sorted(set(params) - set(valid))
        if unknown:
            raise InputError(f"map {spec!r} takes params {valid}, got unknown {unknown}")
        try:
            return builder(**params)
        except InputError:
            raise
        except (ValueError, TypeError) as exc:  # a parameter out of range or of the wrong type
            raise InputError(f"map {spec!r}: {exc}" if isinstance(exc, TypeError) else str(exc)) from None
    if isinstance(spec, str | os.PathLike):
        path = Path(spec)
        if path.suffix == ".json" or path.exists():
            if params:
                raise InputError(f"map params {sorted(params)} cannot apply to map file {str(path)!r}")
            return load_map_file(path)
        raise InputError(f"unknown map {str(spec)!r}: use one of {builtin_names()} "
                         "or a path to a .json map file")
    raise InputError(f"map must be a built-in name, a .json path or a TrackingMap, got {type(spec).__name__}")
