"""Map geometry that the privileged policies share: obstacle corners and vectorised sight tests.

World frame and units as in `vistrack.envs.state` (metres, radians CCW from +x). Obstacle
polygons may come in either orientation; they are normalised to counter-clockwise here.

* `MapCorners` caches, per `TrackingMap`, the convex obstacle vertices (interior angle < pi:
  the only ones an evader can hide behind) strictly inside the map's bounds (a vertex on or
  beyond the walls, like the far ends of the corner map's wedge, cannot be reached), a solver
  `Corner` for each, and all obstacle edges as arrays.
* `vertices_visible(points, mc)` says which convex vertices each point sees: the segment from
  the point to the vertex crosses no obstacle edge properly and does not leave the vertex into
  its own polygon's interior. Grazing another vertex counts as visible.
* `segments_clear(a, b, mc)` is the plain segment test (proper crossings only), used by the
  scripted policies to plan straight moves; it is not the env's line of sight, which stays the
  only authority on who sees whom.

`vertices_visible` runs compiled on every map (`vistrack.policies.map_index`: every edge in
order on small maps, through a uniform grid of the edges on big ones), from one point up: on
pillars it is 15-50x faster than the numpy form over points x vertices x edges at every batch
size (1 point: 3.6 against 54 us; 64 points: 25 against 1,220 us), and the sight tests were
the largest part of `team-mpc`'s rollouts. The numpy form stays as the reference the kernels are
tested against (`vertices_visible_numpy`; same answers, exactly). On big maps
(`MapCorners.indexed`: `vistrack.envs.spatial`'s threshold of edges, or as `spatial.index_mode`
says) the other three queries (`segments_clear`, `edge_clearance`, `inside_obstacle`) run
compiled over the grid too, with memory linear in the points and vertices instead of points x
vertices x edges; their corner games are tabulated per `WEDGE_BIN` of wedge angle (the pursuit
fields' and the tangent evader's lookups).
"""

from __future__ import annotations

import hashlib
import math
import weakref
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from vistrack.envs import spatial
from vistrack.envs.state import TrackingMap
from vistrack.policies.corner import Corner

if TYPE_CHECKING:
    from vistrack.policies.map_index import MapIndex

_EPS = 1e-12
WEDGE_BIN = math.radians(2.0)
"""On indexed (big) maps the corner games are tabulated per 2 degree bin of wedge angles, each bin
played with the table of its centre angle (at most 1 degree off): a random map of 2,000 vertices
has as many distinct angles as corners, and one whole table each (66k nodes, 0.15-0.3 s, 2.6 MB)
would cost minutes and gigabytes; the tables' nodes are solved as decisions read them
(`vistrack.policies.corner.table.TableStack`), so a decision pays for its cells only (~1-3 ms),
and the 90 bins hold at most 240 MB (a run meets a small part of it)."""
@dataclass(frozen=True, eq=False)
class MapCorners:
    """Convex obstacle corners and edges of one map (build with `MapCorners.of`).

    Attributes:
        corners: solver corners of the convex vertices, in vertex order.
        vertices: (M, 2) positions of the convex vertices.
        prev, next: (M, 2) the polygon neighbours of each convex vertex (CCW order).
        wedge: (M,) obstacle angle theta_o of each corner.
        wedge_values: the distinct wedge angles (equal up to 1e-9 rad counts as one), sorted; on
            indexed maps the centres of the `WEDGE_BIN` bins the corners fall in.
        wedge_group: (M,) index of each corner's wedge angle in `wedge_values`.
        rot: (M, 2, 2) world -> local rotations (local = (world - vertex) @ rot[m].T).
        polygon: (M,) index of the obstacle each corner belongs to.
        edges: (K, 2, 2) every obstacle edge (start, end).
        polygons: the obstacles, counter-clockwise.
        edge_starts: (P,) index in `edges` of each polygon's first edge.
        indexed: answer the queries through the grid of `vistrack.policies.map_index` (decided
            at build time by `spatial.use_index` of the edge count).
    """

    corners: tuple[Corner, ...]
    vertices: np.ndarray
    prev: np.ndarray
    next: np.ndarray
    wedge: np.ndarray
    wedge_values: tuple[float, ...]
    wedge_group: np.ndarray
    rot: np.ndarray
    polygon: np.ndarray
    edges: np.ndarray
    polygons: tuple[np.ndarray, ...]
    edge_starts: np.ndarray
    indexed: bool = False
    _cache: dict[str, Any] = field(default_factory=dict, repr=False)

    @property
    def index(self) -> MapIndex:
        """The grid and compiled queries of this map (built on first use)."""
        if "index" not in self._cache:
            from vistrack.policies.map_index import MapIndex

            self._cache["index"] = MapIndex(self)
        return self._cache["index"]

    @classmethod
    def of(cls, tracking_map: TrackingMap) -> MapCorners:
        """The (cached) corners of `tracking_map`: per map object, and per map content (obstacles,
        bounds, the index decision), so that a map loaded again (a new env per tournament task, per
        `play` call) reuses the corners, grid and corner-game tables of the same map built before."""
        cached = _CACHE.get(id(tracking_map))
        if cached is not None and cached[0]() is tracking_map:
            return cached[1]
        key = _content_key(tracking_map)
        mc = _BY_CONTENT.pop(key, None) or cls._build(tracking_map)
        _BY_CONTENT[key] = mc  # most recently used last
        while len(_BY_CONTENT) > _CONTENT_CACHE_SIZE:
            _BY_CONTENT.pop(next(iter(_BY_CONTENT)))
        _CACHE[id(tracking_map)] = (weakref.ref(tracking_map), mc)
        weakref.finalize(tracking_map, _CACHE.pop, id(tracking_map), None)  # no entry outlives its map
        return mc

    @classmethod
    def _build(cls, tracking_map: TrackingMap) -> MapCorners:
        polys = tuple(_ccw(np.asarray(p, dtype=np.float64)) for p in tracking_map.obstacles)
        box = tracking_map.bounds
        corners, verts, prevs, nexts, owner = [], [], [], [], []
        for k, poly in enumerate(polys):
            n = len(poly)
            for i in range(n):
                v, a, b = poly[i], poly[i - 1], poly[(i + 1) % n]
                if cross2(v - a, b - v) <= _EPS * max(1.0, float(np.abs(poly).max())) ** 2:
                    continue  # reflex or straight: nothing hides behind it
                if box is not None and not (box[0] < v[0] < box[2] and box[1] < v[1] < box[3]):
                    continue  # beyond the walls (e.g. the corner map's cut wedge): unreachable
                corners.append(Corner(v, a - v, b - v))  # = Corner.from_polygon(poly, i): poly is CCW
                verts.append(v)
                prevs.append(a)
                nexts.append(b)
                owner.append(k)
        edges = [np.stack([poly, np.roll(poly, -1, axis=0)], axis=1) for poly in polys]
        eye = np.eye(2)
        wedge = np.array([c.wedge_angle for c in corners], dtype=np.float64)
        # group equal angles up to roundoff (a regular pentagon's five 108 degree corners differ
        # by 1e-16): one game table per group, built for the group's first exact angle
        indexed = spatial.use_index(sum(len(p) for p in polys))
        if indexed:  # big maps: bins of WEDGE_BIN, each played with its centre's table (module docstring)
            bins, group = np.unique(np.floor(wedge / WEDGE_BIN), return_inverse=True)
            values = np.minimum((bins + 0.5) * WEDGE_BIN, math.pi - 1e-6)
        else:
            _, first, group = np.unique(np.round(wedge, 9), return_index=True, return_inverse=True)
            values = wedge[first]
        return cls(
            corners=tuple(corners),
            vertices=np.array(verts, dtype=np.float64).reshape(-1, 2),
            prev=np.array(prevs, dtype=np.float64).reshape(-1, 2),
            next=np.array(nexts, dtype=np.float64).reshape(-1, 2),
            wedge=wedge,
            wedge_values=tuple(float(w) for w in values),
            wedge_group=group.astype(np.int64).reshape(-1),
            rot=np.array([c.vec_to_local(eye).T for c in corners], dtype=np.float64).reshape(-1, 2, 2),
            polygon=np.array(owner, dtype=np.int64),
            edges=np.concatenate(edges) if edges else np.zeros((0, 2, 2)),
            polygons=polys,
            edge_starts=np.cumsum([0] + [len(p) for p in polys[:-1]]).astype(np.int64),
            indexed=indexed,
        )

    def to_local(self, points: np.ndarray, index: np.ndarray) -> np.ndarray:
        """Points (N, 2) in the local frames of corners `index` (N,) -> (N, 2)."""
        d = np.asarray(points, dtype=np.float64) - self.vertices[index]
        return np.einsum("nij,nj->ni", self.rot[index], d)

    def vec_to_world(self, vectors: np.ndarray, index: np.ndarray) -> np.ndarray:
        """Local vectors (N, 2) of corners `index` (N,) -> world vectors (N, 2)."""
        return np.einsum("nji,nj->ni", self.rot[index], np.asarray(vectors, dtype=np.float64))


_CACHE: dict[int, tuple[weakref.ref, MapCorners]] = {}
_BY_CONTENT: dict[bytes, MapCorners] = {}
_CONTENT_CACHE_SIZE = 8


def _content_key(tracking_map: TrackingMap) -> bytes:
    """A digest of what `MapCorners._build` reads: the obstacles (shapes and float64 bytes), the
    bounds, and whether a map of that many edges is indexed now (`spatial.index_mode`)."""
    h = hashlib.blake2b(digest_size=20)
    edges = 0
    for poly in tracking_map.obstacles:
        a = np.ascontiguousarray(poly, dtype=np.float64)
        h.update(np.int64(a.shape[0]).tobytes())
        h.update(a.tobytes())
        edges += len(a)
    h.update(repr(tracking_map.bounds).encode())
    h.update(b"indexed" if spatial.use_index(edges) else b"plain")
    return h.digest()


def _ccw(poly: np.ndarray) -> np.ndarray:
    x, y = poly[:, 0], poly[:, 1]
    area2 = float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))
    return poly if area2 > 0 else poly[::-1].copy()


def cross2(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """z-component of the cross product of (..., 2) vectors."""
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _proper_crossings(a: np.ndarray, b: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """(..., 2) segments a-b against (K, 2, 2) edges -> (..., K) proper-crossing mask."""
    a = a[..., None, :]
    b = b[..., None, :]
    c, d = edges[:, 0], edges[:, 1]
    ab = b - a
    cd = d - c
    o1 = cross2(ab, c - a)
    o2 = cross2(ab, d - a)
    o3 = cross2(cd, a - c)
    o4 = cross2(cd, b - c)
    return (o1 * o2 < 0) & (o3 * o4 < 0)


def segments_clear(a: np.ndarray, b: np.ndarray, mc: MapCorners) -> np.ndarray:
    """Whether each segment a[i]-b[i] ((..., 2) arrays) crosses no obstacle edge properly."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    if len(mc.edges) == 0:
        return np.ones(np.broadcast_shapes(a.shape, b.shape)[:-1], dtype=bool)
    if mc.indexed:
        return mc.index.segments_clear(a, b)
    return np.asarray(~_proper_crossings(a, b, mc.edges).any(axis=-1))


def vertices_visible(points: np.ndarray, mc: MapCorners) -> np.ndarray:
    """(N, 2) points -> (N, M) mask: point n sees convex vertex m (compiled; the answers of
    `vertices_visible_numpy`)."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    m = len(mc.vertices)
    if m == 0:
        return np.zeros((len(pts), 0), dtype=bool)
    return mc.index.vertices_visible(pts)  # the same answers (tests/policies/test_map_index.py)


def vertices_visible_numpy(points: np.ndarray, mc: MapCorners) -> np.ndarray:
    """`vertices_visible` as numpy arrays over points x vertices x edges: the reference the
    compiled kernels are tested against (memory N * M * K: small maps and few points only)."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    m = len(mc.vertices)
    if m == 0:
        return np.zeros((len(pts), 0), dtype=bool)
    a = np.broadcast_to(pts[:, None, :], (len(pts), m, 2))
    v = np.broadcast_to(mc.vertices[None], (len(pts), m, 2))
    clear = ~_proper_crossings(a, v, mc.edges).any(axis=-1)
    d = a - v  # direction from the vertex back to the point
    inside = (cross2(mc.next - mc.vertices, d) > 0) & (cross2(mc.vertices - mc.prev, d) > 0)
    return clear & ~inside


def polar(points: np.ndarray) -> np.ndarray:
    """Polar angles in [0, 2 pi) of local-frame points (..., 2)."""
    p = np.asarray(points, dtype=np.float64)
    return np.mod(np.arctan2(p[..., 1], p[..., 0]), 2 * math.pi)


def edge_clearance(points: np.ndarray, mc: MapCorners) -> np.ndarray:
    """(N, 2) points -> (N,) distance to the nearest obstacle edge (inf without obstacles)."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if len(mc.edges) == 0:
        return np.full(len(pts), np.inf)
    if mc.indexed:
        return mc.index.edge_clearance(pts)
    c, d = mc.edges[:, 0], mc.edges[:, 1]
    cd = d - c
    rel = pts[:, None, :] - c  # plain products and sums (no einsum), as the compiled form computes them
    t = (rel[..., 0] * cd[:, 0] + rel[..., 1] * cd[:, 1]) / np.maximum(cd[:, 0] * cd[:, 0] + cd[:, 1] * cd[:, 1], _EPS)
    t = np.clip(t, 0.0, 1.0)
    return np.hypot(pts[:, None, 0] - (c[:, 0] + t * cd[:, 0]), pts[:, None, 1] - (c[:, 1] + t * cd[:, 1])).min(axis=1)


def segment_clearance(a: np.ndarray, b: np.ndarray, mc: MapCorners) -> np.ndarray:
    """(N, 2) segments a-b -> (N,) exact distance to the nearest obstacle edge (0 where one
    crosses or touches an edge; inf without obstacles). Not sampled: the minimum over the whole
    segment."""
    a = np.asarray(a, dtype=np.float64).reshape(-1, 2)
    b = np.asarray(b, dtype=np.float64).reshape(-1, 2)
    if len(mc.edges) == 0:
        return np.full(len(a), np.inf)
    c, d = mc.edges[None, :, 0], mc.edges[None, :, 1]
    p, q = a[:, None, :], b[:, None, :]
    o1, o2 = cross2(q - p, c - p), cross2(q - p, d - p)
    o3, o4 = cross2(d - c, p - c), cross2(d - c, q - c)
    collinear = (o1 == 0) & (o2 == 0)
    meet = (o1 * o2 <= 0) & (o3 * o4 <= 0) & ~collinear

    def point_segment(x: np.ndarray, s0: np.ndarray, s1: np.ndarray) -> np.ndarray:
        v = s1 - s0
        t = np.clip(np.sum((x - s0) * v, axis=-1) / np.maximum(np.sum(v * v, axis=-1), _EPS), 0.0, 1.0)
        return np.hypot(*(x - s0 - t[..., None] * v).transpose(2, 0, 1))

    dist = np.minimum(np.minimum(point_segment(p, c, d), point_segment(q, c, d)),
                      np.minimum(point_segment(c, p, q), point_segment(d, p, q)))
    return np.where(meet, 0.0, dist).min(axis=1)


def inside_obstacle(points: np.ndarray, mc: MapCorners) -> np.ndarray:
    """(N, 2) points -> (N,) whether each lies strictly inside some obstacle (even-odd rule)."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if len(mc.edges) == 0:
        return np.zeros(len(pts), dtype=bool)
    if mc.indexed:
        return mc.index.inside_obstacle(pts)
    a, b = mc.edges[:, 0], mc.edges[:, 1]
    x, y = pts[:, 0:1], pts[:, 1:2]
    straddle = (a[:, 1] > y) != (b[:, 1] > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        xs = a[:, 0] + (y - a[:, 1]) * (b[:, 0] - a[:, 0]) / (b[:, 1] - a[:, 1])
    hits = (straddle & (x < xs)).astype(np.int64)  # (N, K), edges grouped by polygon
    return (np.add.reduceat(hits, mc.edge_starts, axis=1) % 2 == 1).any(axis=1)
