"""Maps for tests (not a test module): a corner map moved and turned."""

from __future__ import annotations

import math

import numpy as np

from vistrack.envs.maps import load_map, validate_map
from vistrack.envs.state import TrackingMap


def moved_corner(deg: float, turn: float, shift: tuple[float, float]) -> tuple[TrackingMap, np.ndarray, np.ndarray]:
    """The built-in corner map turned by `turn` rad about the origin, then shifted (bounds around it)."""
    base = load_map("corner", wedge_deg=deg)
    c, s = math.cos(turn), math.sin(turn)
    rot = np.array([[c, -s], [s, c]])
    poly = base.obstacles[0] @ rot.T + np.asarray(shift)
    b = 8.0  # a box around the apex that the far vertices (cut at 12 m) surround
    bounds = (shift[0] - b, shift[1] - b, shift[0] + b, shift[1] + b)
    return validate_map("moved", [poly.tolist()], bounds), rot, np.asarray(shift)
