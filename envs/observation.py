"""Observation and global-state vectors of the tracking env (layout: `vistrack.envs.tracking`).

Frame: world coordinates in m; every length is divided by the map size L (the larger side of
the view box), positions are taken relative to the box centre, velocities are divided by each
agent's max speed. Ranges hold by construction on a bounded map (so no clipping is paid there);
on an open map agents can leave the view box, and the vectors are clipped to their Box.

Costs that stay flat as maps grow: on maps of `spatial.INDEX_MIN_ITEMS` segments or corners or
more (or as `spatial.index_mode` says), the range scan walks a grid of the segments
(`RayCaster`) and the nearest corners come from a ring search in a grid of the corners
(`grid_kernels.nearest_grid`), both compiled; they return exactly the brute force's scan and
corner list (the same float64 operations per pair; equidistant corners in index order).
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

from vistrack.envs import spatial
from vistrack.envs.maps import convex_vertex_mask
from vistrack.envs.rays import RayCaster, ray_directions
from vistrack.envs.state import TrackingMap
from vistrack.envs.world import World


class Observer:
    """Builds every agent's observation (one (A, D) array per step) and the global state.

    Args:
        tmap: the map.
        world: the env's world (its view box and max speeds fix the normalisation).
        n_pursuers: agents 0..n-1 are pursuers, agents n..n+m-1 the evaders.
        n_rays: range-scan rays (0: none).
        n_corners: nearest convex obstacle corners per observation.
        n_evaders: m, the number of evaders.
    """

    def __init__(self, tmap: TrackingMap, world: World, n_pursuers: int, n_rays: int, n_corners: int,
                 n_evaders: int = 1) -> None:
        n, m = n_pursuers, n_evaders
        a_count = n + m
        self.n, self.m, self.a_count, self.open = n, m, a_count, tmap.bounds is None
        x0, y0, x1, y1 = world.box
        inv = 1.0 / world.scale
        self._inv = inv
        self._centre_n = np.array([(x0 + x1) / 2, (y0 + y1) / 2]) * (2.0 * inv)
        self._inv_speed = (1.0 / world.max_speeds)[:, None]
        # the scan sees every obstacle edge and the walls, in map-size units: it returns the
        # observation values directly
        polys = list(tmap.obstacles)
        if tmap.bounds is not None:
            polys.append(np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]]))
        p = np.concatenate(polys) * inv if polys else np.zeros((0, 2))
        q = np.concatenate([np.roll(x, -1, axis=0) for x in polys]) * inv if polys else np.zeros((0, 2))
        self._rays = RayCaster(ray_directions(n_rays), p, q, 1.0) if n_rays else None
        corners = [x[convex_vertex_mask(x)] for x in tmap.obstacles]
        allc = np.concatenate(corners) if corners else np.zeros((0, 2))
        if tmap.bounds is not None and len(allc):
            allc = allc[(allc[:, 0] > x0) & (allc[:, 0] < x1) & (allc[:, 1] > y0) & (allc[:, 1] < y1)]
        self._corners_n = np.ascontiguousarray(allc * inv).reshape(-1, 2)
        self._corner_cols = np.minimum(np.arange(n_corners), max(len(allc) - 1, 0))
        self._need = min(n_corners, len(allc))  # corners to rank; the columns repeat the last
        self.corner_index = bool(n_corners) and spatial.use_index(len(allc))
        self.corner_grid = spatial.point_grid(self._corners_n) if self.corner_index else spatial.empty_grid()
        # the other agents of each agent, in observation order: a pursuer sees the evaders first,
        # then the other pursuers; an evader the pursuers, then the other evaders (all by index)
        evs = list(range(n, a_count))
        others = [evs + [j for j in range(n) if j != i] if i < n
                  else list(range(n)) + [j for j in evs if j != i] for i in range(a_count)]
        self._others = np.array(others, dtype=np.intp).reshape(a_count, a_count - 1)
        self._rows = np.arange(a_count)[:, None]
        self.o_rays = 5 + 5 * (a_count - 1)
        self.o_corners = self.o_rays + n_rays
        dim = self.o_corners + 2 * n_corners
        low = np.full(dim, -1.0, dtype=np.float32)
        low[4] = 0.0
        low[9:self.o_rays:5] = 0.0
        low[self.o_rays:self.o_corners] = 0.0
        self.low, self.high = low, np.ones(dim, dtype=np.float32)
        s_low = np.full(4 * a_count + 1 + n * m, -1.0, dtype=np.float32)
        s_low[4 * a_count:] = 0.0
        self.state_low, self.state_high = s_low, np.ones_like(s_low)

    def observation_space(self) -> spaces.Box:
        return spaces.Box(self.low, self.high, dtype=np.float32)

    def layout(self) -> list[tuple[str, int]]:
        """The observation's fields in order, as (name, size) pairs (the same for every agent)."""
        return ([("own_position", 2), ("own_velocity", 2), ("elapsed_fraction", 1)]
                + [(f"other_{k}", 5) for k in range(self.a_count - 1)]
                + [("range_scan", self.o_corners - self.o_rays), ("corners", len(self.low) - self.o_corners)])

    def state_space(self) -> spaces.Box:
        return spaces.Box(self.state_low, self.state_high, dtype=np.float32)

    def observe(self, world: World, vis: np.ndarray, elapsed: float) -> np.ndarray:
        """(A, D) float32: row i is agent i's observation. `vis`: (A, A) LOS matrix."""
        a_count = self.a_count
        pn = world.positions * self._inv                          # positions in map-size units
        obs = np.empty((a_count, len(self.low)), dtype=np.float64)
        obs[:, 0:2] = pn * 2.0 - self._centre_n
        own_vel = world.velocities * self._inv_speed
        obs[:, 2:4] = own_vel
        obs[:, 4] = elapsed
        others = self._others
        blk = obs[:, 5:self.o_rays].reshape(a_count, a_count - 1, 5)
        blk[:, :, 0:2] = pn[others] - pn[:, None, :]
        blk[:, :, 2:4] = own_vel[others]
        blk[:, :, 4] = vis[self._rows, others]
        if self._rays is not None:
            obs[:, self.o_rays:self.o_corners] = self._rays(pn)
        if len(self._corner_cols):
            if len(self._corners_n):
                order = self.nearest_corners(pn)[:, self._corner_cols]
                obs[:, self.o_corners:] = (self._corners_n[order] - pn[:, None, :]).reshape(a_count, -1)
            else:
                obs[:, self.o_corners:] = 0.0
        if self.open:
            np.clip(obs, self.low, self.high, out=obs)
        # bounded: every entry is in range by construction (float64 roundoff is far below
        # float32 resolution, so the cast cannot leave the Box)
        return obs.astype(np.float32)

    def nearest_corners(self, pn: np.ndarray) -> np.ndarray:
        """(A, min(K, C)) indices of the corners nearest to each position (map-size units),
        nearest first, equidistant ones in index order (the batched env selects them so too)."""
        if self.corner_index:
            from vistrack.envs.grid_kernels import nearest_grid_many

            out = np.empty((len(pn), self._need), dtype=np.int64)
            nearest_grid_many(np.ascontiguousarray(pn), self._corners_n, self.corner_grid.arrays, self._need, out)
            return out
        return self.nearest_corners_brute(pn)

    def nearest_corners_brute(self, pn: np.ndarray) -> np.ndarray:
        """`nearest_corners` by a stable sort of every corner's squared distance (the reference)."""
        rel = self._corners_n[None, :, :] - pn[:, None, :]                  # (A, C, 2)
        d2 = rel[:, :, 0] * rel[:, :, 0] + rel[:, :, 1] * rel[:, :, 1]
        return np.argsort(d2, axis=1, kind="stable")[:, :self._need]

    def state(self, world: World, vis: np.ndarray, elapsed: float) -> np.ndarray:
        """The global state: own position and velocity of each agent, elapsed fraction, LOS flags
        of every (pursuer, evader) pair, pursuer-major (pursuer i, evader k at i * m + k)."""
        own = np.concatenate([world.positions * (2.0 * self._inv) - self._centre_n,
                              world.velocities * self._inv_speed], axis=1)
        out = np.concatenate([own.ravel(), [elapsed], vis[:self.n, self.n:].ravel()])
        return np.clip(out, self.state_low, self.state_high).astype(np.float32)
