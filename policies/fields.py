"""Pursuit fields (paper §IV): the corner solver applied locally at every shared convex corner.

World frame and units as in `vistrack.envs.state`. For a pursuer at p and an evader at e:

* V* = the convex (non-reflex) obstacle vertices that both p and e see
  (`vistrack.policies.map_corners.vertices_visible`); reflex vertices are never in V*.
* Each vertex i of V* is a local semi-infinite corner (`Corner.from_polygon`: the vertex and
  its two edges). Both players are mapped into its solver frame and the corner game is solved
  there; the solver's heading is mapped back to the world (`MapCorners.vec_to_world`), giving
  v_i and T_i. By default the game is looked up in the tabulated solver answers of
  `vistrack.policies.corner.table` (one table per wedge angle and speed ratio, its nodes solved
  as the lookups meet them, ~1 ms for a decision's new cells; cells across a jump of T* or of the
  strategy are solved exactly);
  ``exact=True`` calls `solve_grid` for every corner (one vectorised call, a wedge angle per row:
  right for many points at once, e.g. quiver plots, ~1-2 ms per decision on `pillars`).
  Corners whose local game says "hidden" (T_i = 0) or "obstacle" are dropped from V*: the
  players do see each other (else the episode would be over), so the infinite wedge that the
  local model extends from the vertex's edges is not the real map there.
* Distance weighting: w_j = 1 for j = argmin_i d_i with d_i = |p - v_i| + |e - v_i|, 0 for the
  others (paper eq. distance). The winner's heading is used whatever its T_j, including the
  solver's star-region convention (towards the vertex) when T_j = inf.
* Time weighting: w_i = 1 / T_i (paper eq. weighted_sum). T_i = inf (the pursuer already
  sees around corner i for good) gives w_i = 0; T_i = 0 cannot occur (dropped, see above),
  and a small positive T_i makes its corner dominate, as the paper intends.
* The field f = sum_i w_i v_i / |sum_i w_i v_i|; the pursuer moves at full speed along
  h = (f + lam * u) / |f + lam * u| where u is the unit vector from p to e and lam
  (`evader_weight`, default 0.5) is the paper's extra term towards the evader.
* Fallback: when no corner contributes (V* empty, every weight zero, or the weighted sum
  cancels), h = u: the pursuer moves straight at the evader (the greedy pursuer).

`field_headings` evaluates the field for many pursuer positions at once (quiver plots);
`FieldPursuer` is the policy (registered as "field-distance" and "field-time").
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from vistrack.envs.state import WorldState
from vistrack.policies.base import heading_to_action
from vistrack.policies.corner import STRATEGIES, solve_grid
from vistrack.policies.corner.table import stack
from vistrack.policies.map_corners import MapCorners, vertices_visible

WEIGHTINGS = ("distance", "time")
HIDDEN, OBSTACLE = STRATEGIES.index("hidden"), STRATEGIES.index("obstacle")


@dataclass(frozen=True)
class LocalSolutions:
    """Corner-game answers for (pursuer, evader, corner) triples.

    Attributes:
        point: (K,) index of the pursuer point of each triple.
        corner: (K,) index into `MapCorners.corners`.
        time: (K,) T_i in s (inf: the pursuer wins around that corner).
        heading: (K, 2) world unit heading v_i.
        code: (K,) strategy code (index into `vistrack.policies.corner.STRATEGIES`; -1 when
            the times come from the table, which does not keep strategies).
    """

    point: np.ndarray
    corner: np.ndarray
    time: np.ndarray
    heading: np.ndarray
    code: np.ndarray


def solve_local(mc: MapCorners, pursuers: np.ndarray, evader: np.ndarray, *, v_p: float, v_e: float,
                exact: bool = False, mask: np.ndarray | None = None,
                sees: np.ndarray | None = None) -> LocalSolutions:
    """Solve the corner game at every corner of V* for each pursuer point against its evader.

    Args:
        mc: the map's corners.
        pursuers: (N, 2) pursuer positions (world).
        evader: (2,) evader position (world), or (N, 2): one per pursuer point (a batch of worlds).
        v_p, v_e: speed bounds in m/s.
        exact: call `solve_grid` for every corner (one call, a wedge angle per row) instead of the
            tabulated game of `vistrack.policies.corner.table` (T* within 1% for > 99%, the
            finite / win verdict exact; about half the cost on `pillars`).
        mask: optional (N, M) extra filter on the (point, corner) pairs.
        sees: optional (N, M) bool, the corners both players of each row see (V*), when the
            caller has them already (`vertices_visible` of the pursuer and of the evader, and-ed):
            replaces the two sight tests; `mask` still applies.

    Returns:
        The non-hidden, non-obstacle triples with their times and world headings.
    """
    p = np.asarray(pursuers, dtype=np.float64).reshape(-1, 2)
    e = _evaders(evader, len(p))
    if sees is None:
        point, corner = _pairs(mc, p, e, mask)
    else:
        if sees.shape != (len(p), len(mc.vertices)):
            raise ValueError(f"sees must have shape ({len(p)}, {len(mc.vertices)}), got {sees.shape}")
        point, corner = np.nonzero(sees if mask is None else sees & mask)
    time = np.empty(len(point))
    heading = np.empty((len(point), 2))
    code = np.empty(len(point), dtype=np.int64)
    if len(point):
        p_loc = mc.to_local(p[point], corner)
        e_loc = mc.to_local(e[point], corner)
        if exact:  # one call for every corner (row k in the frame of its own wedge)
            sol = solve_grid(p_loc, e_loc, wedge_angle=mc.wedge[corner], v_p=v_p, v_e=v_e)
            time, code, heading = sol.time, sol.code, np.nan_to_num(sol.heading)
        else:
            st = stack(tuple(mc.wedge_values), v_e / v_p)
            time, heading = st.query(mc.wedge_group[corner], p_loc, e_loc, v_e=v_e)
            code[:] = -1  # the table keeps no strategies
        heading = mc.vec_to_world(heading, corner)
    keep = (code != HIDDEN) & (code != OBSTACLE) & (time > 0)
    return LocalSolutions(point[keep], corner[keep], time[keep], heading[keep], code[keep])


def _pairs(mc: MapCorners, p: np.ndarray, e: np.ndarray, mask: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """(point, corner) of the corners both players see (V*), in row-major order."""
    e_sees = vertices_visible(e[:1], mc) if e.strides[0] == 0 else vertices_visible(e, mc)
    both = vertices_visible(p, mc) & e_sees
    if mask is not None:
        both &= mask
    point, corner = np.nonzero(both)
    return point, corner


def _distance_field(mc: MapCorners, p: np.ndarray, e: np.ndarray, *, v_p: float, v_e: float,
                    mask: np.ndarray | None) -> np.ndarray:
    """The distance-weighted field (N, 2) from the tabulated game, solving only the unsure corners
    it needs: per point the corners in the order of d = d_p + d_e (then the corner index), each
    unsure one solved exactly (`TableStack.solve`) only when every corner before it is dropped
    (hidden locally, T = 0). The winner is the first corner kept, as if every corner had been
    solved (`solve_local`): an exact answer never depends on the rows beside it."""
    total = np.zeros((len(p), 2))
    point, corner = _pairs(mc, p, e, mask)
    if len(point) == 0:
        return total
    v = mc.vertices[corner]
    d = np.hypot(*(p[point] - v).T) + np.hypot(*(e[point] - v).T)
    order = np.lexsort((corner, d, point))  # per point: smallest d, then lowest corner
    point, corner = point[order], corner[order]
    p_loc, e_loc = mc.to_local(p[point], corner), mc.to_local(e[point], corner)
    st = stack(tuple(mc.wedge_values), v_e / v_p)
    group = mc.wedge_group[corner]
    time, heading, unsure = st.lookup(group, p_loc, e_loc, v_e=v_e)
    dropped = ~unsure & ~(time > 0)
    while True:
        live = np.flatnonzero(~dropped)
        first = live[np.r_[True, point[live][1:] != point[live][:-1]]] if len(live) else live
        need = first[unsure[first]]
        if len(need) == 0:
            break
        st.solve(need, time, heading, group, p_loc, e_loc, v_e=v_e)
        unsure[need] = False
        dropped[need] = ~(time[need] > 0)
    total[point[first]] = mc.vec_to_world(heading[first], corner[first])
    return total


def _evaders(evader: np.ndarray, n: int) -> np.ndarray:
    """(n, 2) evader rows: one (2,) evader broadcast (stride 0), or (n, 2) as given."""
    e = np.asarray(evader, dtype=np.float64)
    if e.shape == (2,):
        return np.broadcast_to(e, (n, 2))
    if e.shape != (n, 2):
        raise ValueError(f"evader must have shape (2,) or ({n}, 2), got {e.shape}")
    return e


def field_headings(mc: MapCorners, pursuers: np.ndarray, evader: np.ndarray, *, v_p: float, v_e: float,
                   weighting: str = "time", evader_weight: float = 0.5,
                   exact: bool = False, mask: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The pursuit-field heading at each pursuer position (against one evader (2,), or one evader
    per pursuer (N, 2): the batched policies' form, row by row the same arithmetic; `mask`: an
    optional (N, M) filter on the corners each point's field may use, as in `solve_local`).

    Returns:
        headings: (N, 2) unit vectors h (see the module docstring; zero only where p == e).
        fallback: (N,) bool, True where no corner contributed and h points at the evader.
    """
    if weighting not in WEIGHTINGS:
        raise ValueError(f"weighting must be one of {WEIGHTINGS}, got {weighting!r}")
    if not np.isfinite(evader_weight) or evader_weight < 0:
        raise ValueError(f"evader_weight must be a finite number >= 0, got {evader_weight!r}")
    p = np.asarray(pursuers, dtype=np.float64).reshape(-1, 2)
    e = _evaders(evader, len(p))
    total = np.zeros((len(p), 2))
    if weighting == "distance" and not exact:
        total = _distance_field(mc, p, e, v_p=v_p, v_e=v_e, mask=mask)
    else:
        loc = solve_local(mc, p, e, v_p=v_p, v_e=v_e, exact=exact, mask=mask)
        if weighting == "time":
            w = np.where(np.isfinite(loc.time), 1.0 / loc.time, 0.0)
            np.add.at(total, loc.point, w[:, None] * loc.heading)
        elif len(loc.point):
            v = mc.vertices[loc.corner]
            d = np.hypot(*(p[loc.point] - v).T) + np.hypot(*(e[loc.point] - v).T)
            order = np.lexsort((loc.corner, d, loc.point))  # per point: smallest d, then lowest corner
            pts = loc.point[order]
            win = order[np.r_[True, pts[1:] != pts[:-1]]]
            total[loc.point[win]] = loc.heading[win]
    u = _unit(e - p)
    f = _unit(total)
    fallback = ~np.any(f != 0, axis=1)
    h = _unit(f + evader_weight * u)
    h = np.where((fallback | ~np.any(h != 0, axis=1))[:, None], u, h)
    return h, fallback


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.hypot(v[..., 0], v[..., 1])[..., None]
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(n > 0, v / np.where(n > 0, n, 1.0), 0.0)


@dataclass
class FieldPursuer:
    """Follows the pursuit field at full speed (paper §IV; see the module docstring).

    Attributes:
        agent: the pursuer it drives.
        weighting: "distance" (argmin d_p + d_e) or "time" (w_i = 1 / T_i).
        evader_weight: lam, weight of the unit vector towards the evader (0 = pure field).
        exact: solve every local corner game exactly (`solve_grid`) instead of looking it up
            in the tabulated game (`vistrack.policies.corner.table`, the default: ~2x faster).
    """

    agent: str
    weighting: str = "time"
    evader_weight: float = 0.5
    exact: bool = False
    last_fallback: bool = field(default=False, init=False)

    def __post_init__(self) -> None:
        if self.weighting not in WEIGHTINGS:
            raise ValueError(f"weighting must be one of {WEIGHTINGS}, got {self.weighting!r}")
        if not np.isfinite(self.evader_weight) or self.evader_weight < 0:
            raise ValueError(f"evader_weight must be a finite number >= 0, got {self.evader_weight!r}")

    def reset(self, seed: int | None = None) -> None:
        self.last_fallback = False

    def act(self, obs: np.ndarray, state: WorldState) -> np.ndarray:
        me = state.positions[self.agent]
        evader = min(state.evaders, key=lambda a: float(np.hypot(*(state.positions[a] - me))))
        h, fb = field_headings(MapCorners.of(state.map), me[None], state.positions[evader],
                               v_p=state.max_speeds[self.agent], v_e=state.max_speeds[evader],
                               weighting=self.weighting, evader_weight=self.evader_weight,
                               exact=self.exact)
        self.last_fallback = bool(fb[0])
        return heading_to_action(h[0])
