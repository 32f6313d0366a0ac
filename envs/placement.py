"""Start positions of an episode: `reset`'s options parsed and checked, the rest drawn.

Frame and units as in `vistrack.envs.state` (world coordinates in m). Every pursuer sees
every evader at the start; agents given in the options are placed exactly, the others drawn
uniformly from the free space (or the map's spawn boxes) with the env's RNG.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from vistrack.envs.errors import InputError
from vistrack.envs.params import MAX_MAGNITUDE, out_of_domain
from vistrack.envs.state import TrackingMap
from vistrack.envs.visibility import line_of_sight
from vistrack.envs.world import World

START_TRIES = 100_000
"""Joint draws before a start where every pursuer sees every evader is given up. Rejection
sampling: on the 500-obstacle random map two pursuers and an evader see each other in 0.085% of
draws (one pursuer: 2.5%), so 10,000 draws failed about once in 5,000 resets; 100,000 fail about
once in 10^37. A larger budget changes no start that a smaller one found (the same draws, in order)."""


def parse_options(options: Mapping[str, Any] | None, world: World, agents: Sequence[str],
                  n_pursuers: int) -> dict[int, np.ndarray]:
    """`reset`'s options -> {agent index: (2,) position}; unrelated keys are ignored.

    "pursuer" means the first pursuer, "evader" the first evader; agent ids work too.

    Raises:
        ValueError: naming the key, for a value that is not a finite (x, y) pair, an agent placed
            twice, or a position whose disc overlaps an obstacle or leaves the bounds.
    """
    placed: dict[int, np.ndarray] = {}
    if not options:
        return placed
    if not isinstance(options, Mapping):
        raise ValueError(f"options must be a dict, got {type(options).__name__}")
    names = {"pursuer": 0, "evader": n_pursuers, **{a: i for i, a in enumerate(agents)}}
    for key, value in options.items():
        if key not in names:
            continue  # unrelated options (PettingZoo's API test passes some)
        try:
            p = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"options[{key!r}] must be an (x, y) pair, got {value!r}") from None
        if p.shape != (2,) or not np.all(np.isfinite(p)):
            raise ValueError(f"options[{key!r}] must be a finite (x, y) pair, got {value!r}")
        if out_of_domain(p):
            raise ValueError(f"options[{key!r}] must be at most {MAX_MAGNITUDE:g} m in magnitude, got {value!r}")
        if names[key] in placed:
            raise ValueError(f"options place {agents[names[key]]} twice")
        if not world.is_free(float(p[0]), float(p[1])):
            raise ValueError(f"options[{key!r}] = {tuple(p.tolist())} overlaps an obstacle or a wall "
                             f"(the agent disc of radius {world.radius} m must be free)")
        placed[names[key]] = p
    return placed


def place_agents(world: World, tmap: TrackingMap, agents: Sequence[str], n_pursuers: int,
                 rng: np.random.Generator, placed: dict[int, np.ndarray]) -> None:
    """Set `world`'s positions (placed ones exactly, the others drawn) and zero its velocities.

    Raises:
        ValueError: if every agent is placed and some pursuer does not see some evader.
        InputError: if no start where every pursuer sees every evader is found.
    """
    n, a_count, occ = n_pursuers, len(agents), tmap.occluders
    spawn = tmap.spawn or {}
    boxes = [spawn.get("pursuer")] * n + [spawn.get("evader")] * (a_count - n)
    if len(placed) == a_count:
        for i in range(n):
            for j in range(n, a_count):
                if not line_of_sight(placed[i], placed[j], occ):
                    who = "the evader" if a_count == n + 1 else agents[j]
                    raise ValueError(f"options: {agents[i]} at {tuple(placed[i].tolist())} "
                                     f"does not see {who} at {tuple(placed[j].tolist())}")
    for _ in range(START_TRIES):
        pos = [placed[i] if i in placed else world.sample_free(rng, _box(boxes[i])) for i in range(a_count)]
        if all(line_of_sight(pos[i], pos[j], occ) for i in range(n) for j in range(n, a_count)):
            world.positions[:] = np.array(pos)
            world.velocities[:] = 0.0
            return
    raise InputError(f"map {tmap.name!r}: no mutually visible start found in {START_TRIES} draws"
                     + (f" with {placed}" if placed else "") + " (the spawn boxes hardly see each other)")


def _box(b: list[float] | None) -> tuple[float, float, float, float] | None:
    """A map's spawn box (validated to 4 numbers by `vistrack.envs.maps.validation`), or None."""
    return None if b is None else (float(b[0]), float(b[1]), float(b[2]), float(b[3]))
