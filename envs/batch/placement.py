"""Batched start placement: `TrackingEnv`'s rejection sampling for many worlds in lockstep.

The scalar env draws each agent's start by rejection (uniform in its spawn box until the disc is
free, `World.sample_free`) and repeats the whole draw until every pursuer sees the evader
(`TrackingEnv._place`). Here every resetting world runs the same loop in lockstep: a world draws
from its own stream (`vistrack.envs.batch.rng`) only when the scalar loop would, so each world
consumes exactly the numbers, and ends at exactly the start, of the scalar env with that stream.
Free tests and sight are the batch kernels (bit-identical / exact); the loops run over draw
rounds, not over worlds (a round handles every world still drawing).
"""

from __future__ import annotations

import numpy as np

from vistrack.envs import placement
from vistrack.envs.batch.rng import PCG64Streams
from vistrack.envs.errors import InputError

TRIES = 10_000  # as World.sample_free
START_TRIES = placement.START_TRIES  # joint draws of a mutually visible start, as the scalar env


class Placer:
    """Draws starts for a batched env.

    Args:
        world: the scalar env's world (view box, radius).
        tmap: the map (spawn boxes).
        n_pursuers: agents 0..n-1 are pursuers, agents n..n+m-1 the evaders.
        motion: the batch's `MotionKernel` (free tests).
        sight: the batch's `SightKernel`.
        n_evaders: m.
    """

    def __init__(self, world, tmap, n_pursuers: int, motion, sight, n_evaders: int = 1) -> None:
        self.n, self.m = n_pursuers, n_evaders
        self.motion, self.sight, self.map = motion, sight, tmap
        spawn = tmap.spawn or {}
        r = world.radius
        self.boxes = []
        for i in range(n_pursuers + n_evaders):
            box = spawn.get("pursuer" if i < n_pursuers else "evader")
            if box is None:
                x0, y0, x1, y1 = world.box
                lo, hi = np.array([x0 + r, y0 + r]), np.array([x1 - r, y1 - r])
            else:
                lo, hi = np.array(box[:2], dtype=np.float64), np.array(box[2:], dtype=np.float64)
            self.boxes.append((lo, hi, box if box is not None else world.box))

    def place(self, rows: np.ndarray, streams: PCG64Streams, placed: dict[int, np.ndarray],
              agents: list[str]) -> np.ndarray:
        """(len(rows), A, 2) starts of worlds `rows`; `placed[i]` (B, 2) fixes agent i's."""
        n = self.n
        a_count = n + self.m
        pos = np.zeros((len(rows), a_count, 2))
        for i, p in placed.items():
            pos[:, i] = p[rows]
        if len(placed) == a_count:  # every agent given: only check that they see each other
            for i in range(n):
                for j in range(n, a_count):
                    sees = self.sight.sees(pos[:, i], pos[:, j])
                    if not sees.all():
                        w = int(np.flatnonzero(~sees)[0])
                        who = "the evader" if self.m == 1 else agents[j]
                        raise ValueError(f"options: in world {rows[w]}, {agents[i]} at {tuple(pos[w, i].tolist())} "
                                         f"does not see {who} at {tuple(pos[w, j].tolist())}")
            return pos
        todo = np.arange(len(rows))
        for _ in range(START_TRIES):
            for i in range(a_count):
                if i not in placed:
                    pos[todo, i] = self._sample_free(rows[todo], streams, i)
            ok = np.ones(len(todo), dtype=bool)
            for i in range(n):
                for j in range(n, a_count):
                    ok &= self.sight.sees(pos[todo, i], pos[todo, j])
            todo = todo[~ok]
            if not len(todo):
                return pos
        raise InputError(f"map {self.map.name!r}: no mutually visible start found in world {rows[todo[0]]}")

    def _sample_free(self, worlds: np.ndarray, streams: PCG64Streams, agent: int) -> np.ndarray:
        """(len(worlds), 2) free positions for `agent`, each drawn until free from its stream."""
        lo, hi, box = self.boxes[agent]
        out = np.zeros((len(worlds), 2))
        todo = np.arange(len(worlds))
        for _ in range(TRIES):
            p = streams.uniform(worlds[todo], lo, hi)
            free = self.motion.free_mask(p)
            out[todo[free]] = p[free]
            todo = todo[~free]
            if not len(todo):
                return out
        raise InputError(f"map {self.map.name!r}: no free position found in {tuple(box)} after "
                           f"{TRIES} tries (radius {self.motion.radius} m) in world {worlds[todo[0]]}")
