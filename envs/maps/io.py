"""The JSON map format: read, write and convert maps (validated on the way in).

One JSON object per file::

    {"name": "my_map",                          # str
     "bounds": [xmin, ymin, xmax, ymax],         # bounding walls, or null for an open plane
     "obstacles": [[[x, y], [x, y], ...], ...],  # simple polygons, >= 3 vertices, either orientation
     "spawn": {"pursuer": [xmin, ymin, xmax, ymax], "evader": [...]},   # optional spawn boxes
     "params": {...}}                            # optional: what the map was built from

A bad file raises an `InputError` (a ValueError) naming the file, the obstacle index and the problem; nothing is
cached, so nothing half-built survives an error.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from vistrack.envs.errors import InputError, parse_json, read_text
from vistrack.envs.maps.validation import validate_map
from vistrack.envs.state import TrackingMap


def map_from_dict(data: Any, source: str = "<dict>") -> TrackingMap:
    """A validated map from the JSON object layout of the module docstring."""
    if not isinstance(data, Mapping):
        raise InputError(f"{source}: a map must be a JSON object, got {type(data).__name__}")
    unknown = set(data) - {"name", "bounds", "obstacles", "spawn", "params"}
    if unknown:
        raise InputError(f"{source}: unknown map keys {sorted(unknown)}")
    for key in ("name", "obstacles"):
        if key not in data:
            raise InputError(f"{source}: missing key {key!r}")
    return validate_map(data["name"], data["obstacles"], data.get("bounds"), data.get("spawn"),
                        data.get("params"), source)



def map_to_dict(tmap: TrackingMap) -> dict[str, Any]:
    """The JSON object of a map (inverse of `map_from_dict`)."""
    out: dict[str, Any] = {"name": tmap.name,
                           "bounds": None if tmap.bounds is None else list(tmap.bounds),
                           "obstacles": [p.tolist() for p in tmap.obstacles]}
    if tmap.spawn is not None:
        out["spawn"] = {k: list(v) for k, v in tmap.spawn.items()}
    if tmap.params:
        out["params"] = dict(tmap.params)
    return out



def load_map_file(path: str | os.PathLike) -> TrackingMap:
    """Read and validate a JSON map file (errors name the file: missing, a directory, not UTF-8,
    invalid or too deeply nested JSON, or a bad map)."""
    p = Path(path)
    source = f"map file {str(p)!r}"
    return map_from_dict(parse_json(read_text(p, "map file"), source), source=source)



def save_map(tmap: TrackingMap, path: str | os.PathLike) -> None:
    """Write a map as JSON (loadable with `load_map(path)`)."""
    Path(path).write_text(json.dumps(map_to_dict(tmap), indent=1), encoding="utf-8")
