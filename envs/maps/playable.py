"""Whether a valid map can be played by agents of a given radius: `check_playable`.

`validate_map` checks a map's shapes; whether agents fit depends on their radius, so the env
checks this when it is built (`TrackingEnv.__init__`; the tournament's config loader too, so a
bad map stops a run before anything is written). The env draws a start by rejection: each agent
uniformly in its region (its spawn box, else the view box shrunk by the radius) until its disc
overlaps nothing (`World.sample_free`, 10,000 tries), the whole start again until every pursuer
sees the evader (`TrackingEnv._place`, 10,000 tries). So a map is playable when

* the bounds leave room for a disc (each side longer than 2 radius);
* each role's free region (its region, minus every obstacle grown by the radius, inside the
  bounds shrunk by the radius) is at least `MIN_FREE` of its region (the rejection draw then
  fails with probability below e^-10);
* some start sees: of `PAIRS` seeded random pairs of free pursuer and evader positions
  (`SEED`), at least one is in line of sight (`vistrack.envs.visibility`, exact). A map where
  none of them see each other is refused: the env's draw would need about as many tries.

Errors are `InputError`s that name the map (its file), the box or the obstacle. Areas use
shapely's buffer (16 segments per quarter circle: the free area is over-estimated by less
than 0.1% of the radius' disc per vertex); sampled positions are tested exactly (distance).
"""

from __future__ import annotations

from collections import OrderedDict

import numpy as np
import shapely
from shapely.geometry import Polygon, box
from shapely.ops import unary_union

from vistrack.envs.errors import InputError
from vistrack.envs.maps.validation import view_box
from vistrack.envs.state import TrackingMap
from vistrack.envs.visibility import line_of_sight_many

MIN_FREE = 1e-3
"""Least free fraction of an agent's start region."""
PAIRS = 64
"""Seeded free positions drawn per role; every pursuer-evader pair of them is tested."""
SEED = 0

_CHECKED: OrderedDict[tuple, None] = OrderedDict()  # maps (by content and radius) found playable
_CACHE_SIZE = 256


def check_playable(tmap: TrackingMap, radius: float, source: str | None = None) -> None:
    """Raise an `InputError` naming `source` and the culprit if agents of `radius` m cannot play.

    Args:
        tmap: a validated map.
        radius: the agents' disc radius in m.
        source: how the error names the map (default ``map 'NAME'``), e.g. ``map file 'x.json'``.
    """
    key = _key(tmap, radius)
    if key in _CHECKED:
        _CHECKED.move_to_end(key)
        return
    where = source or f"map {tmap.name!r}"
    regions = {role: _region(tmap, role, radius, where) for role in ("pursuer", "evader")}
    blocked = unary_union([Polygon(o).buffer(radius, quad_segs=16) for o in tmap.obstacles])
    free = {}
    for role, (name, region, room) in regions.items():
        space = region.intersection(room).difference(blocked) if room is not None else region.difference(blocked)
        if space.area < MIN_FREE * region.area:
            raise InputError(_no_room(tmap, name, region, space.area / region.area, radius, where))
        free[role] = space
    _check_visible_pair(tmap, free, regions, radius, where)
    _CHECKED[key] = None
    if len(_CHECKED) > _CACHE_SIZE:
        _CHECKED.popitem(last=False)


def _key(tmap: TrackingMap, radius: float) -> tuple:
    spawn = tuple(sorted((k, tuple(v)) for k, v in (tmap.spawn or {}).items()))
    return (float(radius), tmap.bounds, spawn, tuple(o.tobytes() for o in tmap.obstacles))


def _region(tmap: TrackingMap, role: str, r: float, where: str) -> tuple[str, Polygon, Polygon | None]:
    """(its name in errors, the region an agent of `role` is drawn from, the room its centre must
    stay in (the bounds shrunk by r; None without bounds))."""
    room = None
    if tmap.bounds is not None:
        x0, y0, x1, y1 = tmap.bounds
        if x1 - x0 <= 2 * r or y1 - y0 <= 2 * r:
            raise InputError(f"{where}: bounds {tmap.bounds} leave no room for an agent of radius {r:g} m "
                             f"(each side must be longer than {2 * r:g} m)")
        room = box(x0 + r, y0 + r, x1 - r, y1 - r)
    spawn = (tmap.spawn or {}).get(role)
    if spawn is not None:
        return f"spawn[{role!r}] {tuple(spawn)}", box(*spawn), room
    x0, y0, x1, y1 = view_box(tmap)
    if x1 - x0 <= 2 * r or y1 - y0 <= 2 * r:
        raise InputError(f"{where}: the view box {view_box(tmap)} leaves no room for an agent of radius {r:g} m")
    return "the arena", box(x0 + r, y0 + r, x1 - r, y1 - r), room


def _no_room(tmap: TrackingMap, name: str, region: Polygon, fraction: float, r: float, where: str) -> str:
    shapes = [Polygon(o).buffer(r, quad_segs=16) for o in tmap.obstacles]
    covering = [i for i, s in enumerate(shapes) if s.covers(region)]
    touching = [i for i, s in enumerate(shapes) if s.intersects(region)]
    disc = f"an agent of radius {r:g} m"
    if covering:
        what = f"obstacle {covering[0]} covers {name}"
    elif touching and fraction == 0.0:
        what = f"obstacles {', '.join(map(str, touching))} together cover {name}"
    elif fraction == 0.0:
        what = f"{name} lies within {r:g} m of the bounds' walls"
    else:
        culprit = f" (obstacles {', '.join(map(str, touching))})" if touching else ""
        what = (f"only {100 * fraction:.3g}% of {name} is free{culprit}; the env draws starts by rejection "
                f"and needs at least {100 * MIN_FREE:g}%")
    return f"{where}: {what}: no free position for {disc}"


def _check_visible_pair(tmap: TrackingMap, free: dict[str, Polygon], regions: dict, r: float, where: str) -> None:
    rng = np.random.default_rng(SEED)
    pts = {role: _sample(space, tmap, r, rng) for role, space in free.items()}
    if len(pts["pursuer"]) == 0 or len(pts["evader"]) == 0:
        return  # free area but no exactly free sample in it (roundoff slivers): left to the env's draw
    p, e = pts["pursuer"], pts["evader"]
    if line_of_sight_many(p, e, tmap.occluders).any():  # the diagonal pairs first: usually enough
        return
    a = np.repeat(p, len(e), axis=0)
    b = np.tile(e, (len(p), 1))
    if line_of_sight_many(a, b, tmap.occluders).any():
        return
    hull = free["pursuer"].union(free["evader"]).convex_hull
    between = [i for i, o in enumerate(tmap.obstacles) if Polygon(o).intersects(hull)]
    culprit = f"; obstacles {', '.join(map(str, between))} stand between them" if between else ""
    raise InputError(f"{where}: no mutually visible start: no free position in {regions['pursuer'][0]} sees one "
                     f"in {regions['evader'][0]} ({len(a)} seeded pairs tested{culprit})")


def _sample(space: Polygon, tmap: TrackingMap, r: float, rng: np.random.Generator) -> np.ndarray:
    """Up to PAIRS uniform positions of `space` whose disc is exactly clear of every obstacle."""
    x0, y0, x1, y1 = space.bounds
    obstacles = [Polygon(o) for o in tmap.obstacles]
    out: list[np.ndarray] = []
    for _ in range(20):
        cand = rng.uniform([x0, y0], [x1, y1], size=(8 * PAIRS, 2))
        ok = shapely.contains_xy(space, cand[:, 0], cand[:, 1])
        for o in obstacles:
            ok &= shapely.distance(o, shapely.points(cand)) >= r
        out.extend(cand[ok])
        if len(out) >= PAIRS:
            break
    return np.array(out[:PAIRS]).reshape(-1, 2)
