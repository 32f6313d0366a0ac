"""Random corner games in the solver's frame (see `solver`): the sample the tests and scripts draw.

A draw is one game (wedge angle theta, speed ratio a = v_e / v_p with v_p = 1) and `n` random
(pursuer, evader) pairs in the free region: radii uniform in `radius`, polar angles uniform in
[0, 2 pi - theta). The random numbers are drawn in a fixed order (theta, a, radii, angles), so a
seeded generator gives the same sample wherever it is drawn.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np


class RandomGame(NamedTuple):
    """One random game: the wedge angle (rad), v_e / v_p, and (n, 2) pursuer and evader starts."""

    wedge_angle: float
    ratio: float
    pursuers: np.ndarray
    evaders: np.ndarray


def random_game(rng: np.random.Generator, n: int, wedge_deg: tuple[float, float] = (30.0, 150.0),
                ratio: tuple[float, float] = (0.3, 1.5),
                radius: tuple[float, float] = (0.5, 5.0)) -> RandomGame:
    """Draw one game and `n` start pairs (module docstring); ranges are (low, high) uniform."""
    theta = float(rng.uniform(math.radians(wedge_deg[0]), math.radians(wedge_deg[1])))
    a = float(rng.uniform(*ratio))
    r = rng.uniform(radius[0], radius[1], (n, 2))
    psi = rng.uniform(0.0, 2 * math.pi - theta, (n, 2))
    pts = np.stack([r * np.cos(psi), r * np.sin(psi)], axis=-1)
    return RandomGame(theta, a, pts[:, 0], pts[:, 1])
