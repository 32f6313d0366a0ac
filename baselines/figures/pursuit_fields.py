"""Figures of the pursuit fields (paper §IV): quiver plots and the trajectory comparison.

World frame and units as in `vistrack.envs.state` (metres). Obstacles are grey, the evader a
red dot, the pursuer a blue dot, the convex corners the evader sees black crosses (V* at a
pursuer position is the subset of them that the pursuer sees too).

* ``field_distance`` / ``field_time``: the pursuit field (`vistrack.policies.fields`, exact
  local games, no evader term: the field itself, as in the paper's Figs. distance and vec1)
  at a grid of pursuer positions for the fixed evader; the region hidden from the evader is
  shaded blue. Grey arrows mark the fallback (no corner of V* contributes: V* is empty, or
  for the time weighting every T_i is infinite; the heading points at the evader). The distance figure also
  joins an example pursuer and the evader to the corner that dominates there (dashed).
* ``field_trajectories``: the evader on a scripted waypoint path (unknown to the pursuer), chased
  from the same start by the time-weighted and by the distance-weighted field pursuer (both
  with the default evader term), with each tracking time in the legend (the paper's Fig.
  general_traj). A pursuer's path ends where it lost the evader.

matplotlib is imported here only (by the `vistrack fields` command); figures are
`matplotlib.figure.Figure` objects, no pyplot state.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Polygon

from vistrack.envs.errors import InputError
from vistrack.envs.maps.validation import point_problem, view_box
from vistrack.envs.params import GameFields, GameParams
from vistrack.envs.state import TrackingMap
from vistrack.policies.base import Policy
from vistrack.policies.evaders import WaypointEvader
from vistrack.policies.fields import FieldPursuer, field_headings, solve_local
from vistrack.policies.map_corners import MapCorners, edge_clearance, inside_obstacle, vertices_visible
from vistrack.policies.play import EpisodeResult, play

FIGURES = ("field_distance", "field_time", "field_trajectories")
PURSUER_COLOURS = {"time": "#2e7d32", "distance": "#1565c0"}  # green and blue, as in the paper


# The hand-picked scene of the docs' figures on "pillars" (docs/figures/field_*.png).
PILLARS_SCENE: dict[str, Any] = {
    "evader": (10.0, 11.5),
    "pursuer": (3.0, 9.0),
    "waypoints": ((10.0, 11.5), (9.5, 18.5), (18.5, 18.5), (18.5, 11.5), (11.0, 11.0), (10.5, 2.0)),
    "evader_start": (6.0, 10.0),
}
SCENE_POINTS = tuple(PILLARS_SCENE)


@dataclass(frozen=True)
class FieldScene(GameFields):
    """What the figures show.

    Attributes:
        map_name: a built-in map name or a JSON map file (default the multi-obstacle "pillars").
        evader: the evader of the quiver plots.
        pursuer: the example pursuer of the distance figure (and the trajectories' start).
        waypoints: the evader's scripted path in the trajectory comparison.
        evader_start: where that path starts.
        game: the game of the trajectory comparison (`GameParams`; a 0.1 s step, coarser than the
            env's default, keeps the figure quick); its v_p, v_e also set the quiver plots.
        arrows: quiver arrows per side.

    The four points left None come from the map (`map_scene`): on "pillars" the hand-picked
    scene of the docs' figures, on any other map its seeded start and a seeded random path.
    Every given or derived position must hold an agent of the map (else `InputError`).
    """

    map_name: str = "pillars"
    evader: tuple[float, float] | None = None
    pursuer: tuple[float, float] | None = None
    waypoints: tuple[tuple[float, float], ...] | None = None
    evader_start: tuple[float, float] | None = None
    game: GameParams = GameParams(dt=0.1)
    arrows: int = 28

    def __post_init__(self) -> None:
        missing = [k for k in SCENE_POINTS if getattr(self, k) is None]
        if missing:
            derived = map_scene(self.map_name, self.game)
            for k in missing:
                object.__setattr__(self, k, derived[k])
        tmap = self.tracking_map()
        for k in ("evader", "pursuer", "evader_start"):
            problem = point_problem(tmap, getattr(self, k))
            if problem:
                raise InputError(f"FieldScene.{k}: {problem}")

    def tracking_map(self) -> TrackingMap:
        from vistrack.envs.maps import load_map

        return load_map(self.map_name)


def map_scene(map_name: str, game: GameParams) -> dict[str, Any]:
    """The scene's four points for a map: `PILLARS_SCENE` on "pillars"; elsewhere the env's start
    of seed 0 (the pursuer, and the evader both for the quiver plots and as the path's start)
    and 6 random free waypoints from it (`random_path`, seed 0, as the `waypoints` evader's)."""
    if map_name == "pillars":
        return dict(PILLARS_SCENE)
    from vistrack.envs.tracking import TrackingEnv
    from vistrack.policies.evaders import random_path

    env = TrackingEnv(map=map_name, **game.as_dict())
    env.reset(seed=0)
    state = env.world_state()
    p = tuple(float(v) for v in state.positions["pursuer_0"])
    e = tuple(float(v) for v in state.positions["evader_0"])
    path = random_path(state.map, np.asarray(e), 6, np.random.default_rng(0), 2.0 * game.radius)
    env.close()
    return {"evader": e, "pursuer": p, "evader_start": e,
            "waypoints": tuple((float(x), float(y)) for x, y in path)}


def _axes(tmap: TrackingMap, title: str) -> tuple[Figure, Axes]:
    fig = Figure(figsize=(6.0, 6.0), layout="constrained")
    ax = fig.add_subplot()
    for poly in tmap.obstacles:
        ax.add_patch(Polygon(poly, closed=True, facecolor="#9e9e9e", edgecolor="#424242", lw=0.8))
    x0, y0, x1, y1 = view_box(tmap)  # the bounds, else the box the env samples and draws
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title, fontsize=10)
    return fig, ax


def field_figure(scene: FieldScene, weighting: str) -> Figure:
    """The pursuit field of one weighting as a quiver over pursuer positions."""
    tmap = scene.tracking_map()
    mc = MapCorners.of(tmap)
    x0, y0, x1, y1 = view_box(tmap)
    xs = np.linspace(x0, x1, scene.arrows + 2)[1:-1]
    ys = np.linspace(y0, y1, scene.arrows + 2)[1:-1]
    gx, gy = np.meshgrid(xs, ys)
    pts = np.column_stack([gx.ravel(), gy.ravel()])
    pts = pts[~inside_obstacle(pts, mc) & (edge_clearance(pts, mc) > 0.1)]
    e = np.asarray(scene.evader, dtype=np.float64)
    h, fallback = field_headings(mc, pts, e, v_p=scene.v_p, v_e=scene.v_e, weighting=weighting,
                                 evader_weight=0.0, exact=True)
    label = {"distance": "distance-based (argmin d_p + d_e)", "time": "time-based (w_i = 1/T_i)"}[weighting]
    fig, ax = _axes(tmap, f"pursuit field, {label}; evader at ({e[0]:.4g}, {e[1]:.4g})")
    _shadow(ax, tmap, e)
    kw: dict[str, Any] = {"angles": "xy", "scale_units": "xy", "scale": 1.6, "width": 0.003, "pivot": "middle"}
    ax.quiver(*pts[~fallback].T, *h[~fallback].T, color="black", **kw)
    if fallback.any():
        ax.quiver(*pts[fallback].T, *h[fallback].T, color="#bdbdbd", **kw)
    seen = vertices_visible(e[None], mc)[0]
    ax.plot(*mc.vertices[seen].T, "x", color="black", ms=9, mew=2, label="convex corners the evader sees")
    if weighting == "distance":
        p = np.asarray(scene.pursuer, dtype=np.float64)
        loc = solve_local(mc, p[None], e, v_p=scene.v_p, v_e=scene.v_e, exact=True)
        if len(loc.corner):
            d = (np.hypot(*(mc.vertices[loc.corner] - p).T) + np.hypot(*(mc.vertices[loc.corner] - e).T))
            v = mc.vertices[loc.corner[int(np.argmin(d))]]
            ax.plot([p[0], v[0]], [p[1], v[1]], "--", color="#1565c0", lw=1.2)
            ax.plot([e[0], v[0]], [e[1], v[1]], "--", color="#c62828", lw=1.2)
        ax.plot(*p, "o", color="#1565c0", ms=9, label="pursuer (example)")
    ax.plot(*e, "o", color="#c62828", ms=9, label="evader")
    if fallback.any():
        ax.plot([], [], color="#bdbdbd", lw=2, label="fallback: no corner of V*, towards the evader")
    ax.legend(loc="best", fontsize=7, framealpha=0.9)
    return fig


def _shadow(ax: Axes, tmap: TrackingMap, evader: np.ndarray, cells: int = 200) -> None:
    """Shade the free space hidden from the evader (there the game is already over)."""
    from vistrack.envs.visibility import line_of_sight_many

    x0, y0, x1, y1 = view_box(tmap)
    gx, gy = np.meshgrid(np.linspace(x0, x1, cells), np.linspace(y0, y1, cells))
    pts = np.column_stack([gx.ravel(), gy.ravel()])
    hidden = ~line_of_sight_many(pts, evader, tmap)
    ax.imshow(hidden.reshape(cells, cells), origin="lower", extent=(x0, x1, y0, y1), cmap="Blues",
              vmin=0, vmax=4, alpha=0.6, interpolation="nearest")
    ax.plot([], [], "s", color="#c6dbef", ms=8, label="hidden from the evader")


def trajectory_runs(scene: FieldScene) -> dict[str, EpisodeResult]:
    """The waypoint evader against each field pursuer from the same start (recorded)."""
    assert scene.pursuer is not None and scene.evader_start is not None  # filled in by __post_init__
    start = {0: {"pursuer_0": scene.pursuer, "evader_0": scene.evader_start}}
    kw = {"map": scene.map_name, **scene.game.as_dict()}
    runs = {}
    for weighting in ("time", "distance"):
        lineup: dict[str, str | Policy] = {"pursuer_0": FieldPursuer("pursuer_0", weighting=weighting),
                  "evader_0": WaypointEvader("evader_0", waypoints=scene.waypoints)}
        runs[weighting] = next(play(lineup, [0], env_kwargs=kw, starts=start, record=True))
    return runs


def trajectory_figure(scene: FieldScene, runs: dict[str, EpisodeResult] | None = None) -> Figure:
    runs = runs or trajectory_runs(scene)
    tmap = scene.tracking_map()
    fig, ax = _axes(tmap, "evader on a scripted path vs the two pursuit-field pursuers")
    longest = max(runs.values(), key=lambda r: r.steps)
    assert longest.trajectory is not None  # played with record=True
    ev = longest.trajectory["evader_0"]
    ax.plot(*ev.T, color="#c62828", lw=1.6, label="evader (scripted path)")
    wp = np.asarray(scene.waypoints)
    ax.plot(*wp.T, "o", mfc="none", color="#c62828", ms=5, lw=0)
    for weighting, r in runs.items():
        assert r.trajectory is not None
        tr = r.trajectory["pursuer_0"]
        end = "tracked to the end" if r.winner == "pursuer" else "lost it"
        ax.plot(*tr.T, color=PURSUER_COLOURS[weighting], lw=1.6,
                label=f"{weighting}-based field: {r.tracking_time:.1f} s ({end})")
        if r.broke_at is not None:
            ax.plot(*r.broke_at, "*", color=PURSUER_COLOURS[weighting], ms=12, mec="black")
    ax.plot(*np.asarray(scene.pursuer), "o", color="#1565c0", ms=8)
    ax.plot(*np.asarray(scene.evader_start), "o", color="#c62828", ms=8)
    ax.legend(loc="best", fontsize=7, framealpha=0.9, title=f"tracking time (of {scene.horizon:g} s)",
              title_fontsize=7)
    return fig


def write_figures(scene: FieldScene, out: str | Path, names: Sequence[str] = FIGURES) -> list[Path]:
    """Write the named figures as ``<name>.png`` under `out`; returns the paths."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for name in names:
        if name == "field_distance":
            fig = field_figure(scene, "distance")
        elif name == "field_time":
            fig = field_figure(scene, "time")
        elif name == "field_trajectories":
            fig = trajectory_figure(scene)
        else:
            raise InputError(f"unknown figure {name!r}; choose from {', '.join(FIGURES)}")
        path = out / f"{name}.png"
        fig.savefig(path, dpi=80)
        paths.append(path)
    return paths
