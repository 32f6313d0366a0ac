"""The tournament's view of maps: built-in names, building a map from config, corner detection.

Map parameters are those of `vistrack.envs.maps.load_map` (e.g. ``wedge_angle`` in rad
for ``corner``, ``map_seed`` and ``n_obstacles`` for ``random``), plus ``wedge_deg``, the
corner's wedge angle in degrees (converted to ``wedge_angle``). A map is a corner map,
on which T* of the corner game is computed for every episode, when it carries a
``wedge_angle`` parameter (the test the corner pursuer uses too,
`vistrack.policies.corner_pursuer.exact_corner`): the built-in corner map is exactly the
corner solver's frame (vertex at the origin, edges along polar angles 0 and -wedge).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from vistrack.envs.state import TrackingMap


def builtin_names() -> list[str]:
    """Names of the env's built-in maps."""
    from vistrack.envs.maps import builtin_names as names

    return list(names())


def build(name: str, params: Mapping[str, Any]) -> TrackingMap:
    """Build (and validate) a map from a built-in name or JSON path and its parameters.

    Raises:
        ValueError: bad parameters or map file (the message names them).
    """
    from vistrack.envs.maps import load_map

    p = dict(params)
    if "wedge_deg" in p:
        deg = p.pop("wedge_deg")
        if "wedge_angle" in p:
            raise ValueError("give wedge_deg or wedge_angle, not both")
        if isinstance(deg, bool) or not isinstance(deg, int | float) or not 0 < deg < 180:
            raise ValueError(f"wedge_deg must be a number of degrees in (0, 180), got {deg!r}")
        p["wedge_angle"] = math.radians(deg)
    return load_map(name, **p)


def corner_wedge(tmap: TrackingMap) -> float | None:
    """The wedge angle (rad) of a corner map, None for any other map."""
    if "wedge_angle" in tmap.params:
        return float(tmap.params["wedge_angle"])
    return None
