"""Maps: the JSON map format, its validation, the built-in maps and `load_map`.

Frame and units as in `vistrack.envs.state` (metres, radians counter-clockwise from +x).

Modules: `validation` (`validate_map`,
shapely checks with errors naming the source, the obstacle index and the problem), `io` (the
JSON format), `builtins` (corner, pillars, office, random; each a function of its map
parameters), `catalog` (`BUILTIN_MAPS`, `load_map`), `playable` (`check_playable`: room for the
agents, free spawn boxes, a mutually visible start, for a given agent radius) and `wedge`
(`find_wedge`: whether a map is the corner game, from its geometry). A map's parameters travel with it:
``load_map("corner", wedge_angle=1.2)`` and ``TrackingMap.params``; the env takes them as
``EnvConfig.map_params``.
"""

from vistrack.envs.maps.builtins import (
           CORNER_HALF,
           CORNER_WEDGE_DEG,
           corner_map,
           office_map,
           pillars_map,
           random_map,
)
from vistrack.envs.maps.catalog import (
           BUILTIN_MAPS,
           MapSource,
           builtin_names,
           load_map,
           map_defaults,
           map_source,
)
from vistrack.envs.maps.io import load_map_file, map_from_dict, map_to_dict, save_map
from vistrack.envs.maps.validation import ROLES, validate_map, view_box
from vistrack.envs.polygons import convex_pieces, convex_vertex_mask, is_convex, signed_area

__all__ = ["BUILTIN_MAPS", "CORNER_HALF", "CORNER_WEDGE_DEG", "ROLES", "MapSource", "builtin_names", "convex_pieces",
           "convex_vertex_mask", "corner_map", "is_convex", "load_map", "load_map_file", "map_defaults",
           "map_from_dict", "map_source", "map_to_dict", "office_map", "pillars_map", "random_map", "save_map",
           "signed_area", "validate_map", "view_box"]
