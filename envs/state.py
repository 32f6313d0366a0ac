"""Plain data shared by the env and every policy: a map and a snapshot of the world.

Frame and units: world coordinates in metres (any consistent length unit), time in
seconds, angles in radians counter-clockwise from +x. Obstacles are simple polygons
given counter-clockwise, as float arrays of shape (n, 2); concave ones are allowed
here (the physics decomposes them into convex pieces).

`WorldState` is the one documented accessor through which privileged (analytic)
policies see the exact world: `TrackingEnv.world_state()` returns it every step and
`vistrack.policies.play` hands it to `Policy.act(obs, state)`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from vistrack.envs.visibility import Occluders


@dataclass(frozen=True, eq=False)
class TrackingMap:
    """A polygonal environment.

    Attributes:
        name: map name (built-in name or file stem).
        obstacles: simple polygons, each an (n, 2) float array, counter-clockwise.
        bounds: (xmin, ymin, xmax, ymax) of the bounding walls, or None for an open plane.
        spawn: optional spawn boxes, e.g. {"pursuer": [xmin, ymin, xmax, ymax], "evader": [...]}.
        params: parameters the map was built from (e.g. {"wedge_angle": 1.5708} for `corner`).
    """

    name: str
    obstacles: tuple[np.ndarray, ...]
    bounds: tuple[float, float, float, float] | None = None
    spawn: dict[str, list[float]] | None = None
    params: dict[str, Any] = field(default_factory=dict)

    @cached_property
    def pieces(self) -> tuple[tuple[np.ndarray, ...], ...]:
        """Each obstacle split into convex counter-clockwise pieces (for pymunk; built once)."""
        from vistrack.envs.polygons import convex_pieces

        return tuple(tuple(convex_pieces(p)) for p in self.obstacles)

    @cached_property
    def occluders(self) -> Occluders:
        """The obstacles prepared for `vistrack.envs.visibility` sight tests (built once)."""
        from vistrack.envs.visibility import Occluders

        return Occluders(self.obstacles)


@dataclass(frozen=True, eq=False)
class WorldState:
    """Exact state of one env at one step (a snapshot: arrays are copies).

    Attributes:
        map: the map of this episode.
        time: elapsed episode time in s.
        dt: control period in s.
        positions: agent id -> (2,) position.
        velocities: agent id -> (2,) velocity in m/s.
        max_speeds: agent id -> speed bound in m/s.
        radius: agents' collision radius in m (line of sight runs between centres).
        visible: agent id of each pursuer -> whether it sees the evader now (with several
            evaders: whether it sees at least one evader still in the episode).
        sees: (pursuer id, evader id) -> whether that pursuer sees that evader now, for every
            evader still in the episode (empty in snapshots that do not fill it).
        escaped: the evaders that have left the episode (hidden from every pursuer); their
            bodies stay where they escaped, in `positions`, with zero velocity.
    """

    map: TrackingMap
    time: float
    dt: float
    positions: dict[str, np.ndarray]
    velocities: dict[str, np.ndarray]
    max_speeds: dict[str, float]
    radius: float
    visible: dict[str, bool]
    sees: dict[tuple[str, str], bool] = field(default_factory=dict)
    escaped: frozenset[str] = frozenset()

    @property
    def pursuers(self) -> list[str]:
        return [a for a in self.positions if a.startswith("pursuer")]

    @property
    def evaders(self) -> list[str]:
        """The evaders still in the episode, in index order (escaped ones left out)."""
        return [a for a in self.positions if a.startswith("evader") and a not in self.escaped]
