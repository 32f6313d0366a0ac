"""Figures of the corner game (paper §III): partitions, vector field and example trajectories.

Frame: the solver's (see `vistrack.policies.corner`): the obstacle is the wedge with vertex at
the origin O between polar angles -theta_o and 0; free space runs counter-clockwise from the
+x axis; the star region S* = [pi - theta_o, pi] is bounded by the two dashed rays. Every
figure shows the view [-extent, extent]^2 around O, the obstacle as a filled hatched wedge,
the evader as a red dot and the pursuer as a blue dot.

The figures (`FIGURES`, written as ``corner_<name>.png`` by `corner_figures.write_figures`):

* ``evader_partition``: T* over pursuer start positions for the fixed evader (the paper's
  Fig. e_par_holo); light yellow = infinite time (pursuer wins), time 0 = evader hidden.
* ``strategy``: the pursuer's strategy over the same grid in the paper's six categories
  (Fig. strategy_partition).
* ``vector_field``: the optimal initial headings (Fig. vector) over the strategy partition.
* ``pursuer_partition``: T* over evader start positions for the fixed pursuer (Fig. p_par).
* ``class1`` / ``class2``: one optimal trajectory of each class with the evader's reachable
  disc, the terminal line l_f and, for class 2, the switching line l_T1 and the curve traced
  by the disc's tangency point (Figs. optimal, findT1, case2path). Unless a pursuer is given,
  the example is the grid cell of that class with the clearest picture (see `pick_example`).

matplotlib is imported here only; nothing else in the package imports this module except the
`vistrack partition` command. Figures are `matplotlib.figure.Figure` objects (no pyplot state).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import matplotlib as mpl
import numpy as np
from matplotlib import colors
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.image import AxesImage
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, Polygon

from vistrack.envs.errors import InputError
from vistrack.policies.corner import STRATEGIES, GridSolution, solve_grid
from vistrack.policies.corner import geometry as geo
from vistrack.policies.corner.geometry import validate_parameters

FIGURES = ("evader_partition", "strategy", "vector_field", "pursuer_partition", "class1", "class2")
"""Figure names, in the order they are written."""

INF_COLOUR = "#fff59d"  # light yellow: infinite tracking time (the paper's pursuer-win colour)
OBSTACLE_COLOUR = "#2e3a59"  # dark blue, as in the paper
STRATEGY_COLOURS = ("#fff59d", "#a5d6a7", "#64b5f6", "#f06292", "#bdbdbd", OBSTACLE_COLOUR)
STRATEGY_LABELS = (
    "1 star: stay in S* (any motion)",
    "2 to_star: shortest path to S*",
    "3 class 1: straight line",
    "4 class 2: line, then along l_t",
    "5 hidden: evader not visible",
    "6 obstacle",
)
EVADER_COLOUR, PURSUER_COLOUR = "#d62728", "#1f4fd6"
_TIME_CMAP = colors.ListedColormap(mpl.colormaps["viridis"](np.linspace(0.0, 0.85, 256)))


def default_players(wedge_angle: float) -> tuple[tuple[float, float], tuple[float, float]]:
    """(evader, pursuer) defaults that show every region: the evader in U next to S* (polar angle
    0.9 (pi - theta_o), 2.53 from O: about (0.4, 2.5) for the right angle, like the paper's red dot);
    the pursuer in L (polar angle pi + 0.57 (pi - theta_o), 3.2 from O: about (-2, -2.5))."""
    u = math.pi - wedge_angle
    e = 2.53 * np.array([math.cos(0.9 * u), math.sin(0.9 * u)])
    p = 3.2 * np.array([math.cos(math.pi + 0.57 * u), math.sin(math.pi + 0.57 * u)])
    return (float(e[0]), float(e[1])), (float(p[0]), float(p[1]))


@dataclass(frozen=True)
class CornerScene:
    """One corner game and the view the figures show.

    Attributes:
        wedge_angle: obstacle angle theta_o in (0, pi), radians.
        v_p, v_e: speed bounds (> 0).
        evader: (x, y) of the evader for the evader-based figures and the examples.
        pursuer: (x, y) of the pursuer for the pursuer-based partition.
        extent: half width of the square view around O.
        resolution: grid cells per side of the partitions.
    """

    wedge_angle: float
    v_p: float
    v_e: float
    evader: tuple[float, float]
    pursuer: tuple[float, float]
    extent: float = 5.0
    resolution: int = 300

    def __post_init__(self) -> None:
        validate_parameters(self.wedge_angle, self.v_p, self.v_e)
        if not (math.isfinite(self.extent) and self.extent > 0):
            raise InputError(f"extent must be a finite number > 0, got {self.extent!r}")
        if int(self.resolution) != self.resolution or self.resolution < 2:
            raise InputError(f"resolution must be an integer >= 2, got {self.resolution!r}")
        for name in ("evader", "pursuer"):
            self.check_point(getattr(self, name), name)

    def check_point(self, point: Sequence[float], name: str) -> np.ndarray:
        """`point` as an array; ValueError naming `name` if it is not finite, in the obstacle or out of view."""
        q = np.asarray(point, dtype=np.float64)
        if q.shape != (2,) or not np.all(np.isfinite(q)):
            raise InputError(f"{name} must be two finite numbers (x, y), got {point!r}")
        if geo.in_obstacle(q, self.wedge_angle):
            raise InputError(f"{name} {tuple(q.tolist())} is inside the obstacle "
                             f"(wedge of {math.degrees(self.wedge_angle):g} deg below the +x axis)")
        if np.max(np.abs(q)) > self.extent:
            raise InputError(f"{name} {tuple(q.tolist())} is outside the view [-{self.extent:g}, {self.extent:g}]^2")
        return q

    def cell_centres(self) -> tuple[np.ndarray, np.ndarray]:
        """(xs, (resolution^2, 2) points): cell centres of the square grid, row-major from the bottom."""
        n = int(self.resolution)
        xs = -self.extent + (np.arange(n) + 0.5) * (2 * self.extent / n)
        x, y = np.meshgrid(xs, xs)
        return xs, np.stack([x.ravel(), y.ravel()], axis=1)

    def evader_grid(self) -> GridSolution:
        """Solutions for every pursuer cell against the fixed evader."""
        _, pts = self.cell_centres()
        return solve_grid(pts, np.asarray(self.evader, float), wedge_angle=self.wedge_angle, v_p=self.v_p,
                          v_e=self.v_e)

    def pursuer_grid(self) -> GridSolution:
        """Solutions for the fixed pursuer against every evader cell."""
        _, pts = self.cell_centres()
        return solve_grid(np.asarray(self.pursuer, float), pts, wedge_angle=self.wedge_angle, v_p=self.v_p,
                          v_e=self.v_e)


# --------------------------------------------------------------------------------------------- drawing
def _scene_axes(scene: CornerScene, title: str, width: float = 6.4) -> tuple[Figure, Axes]:
    fig = Figure(figsize=(width, 5.0), dpi=100, layout="constrained")
    ax = fig.add_subplot()
    ax.set_xlim(-scene.extent, scene.extent)
    ax.set_ylim(-scene.extent, scene.extent)
    ax.set_aspect("equal")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_title(title, fontsize=10)
    return fig, ax


def draw_corner(ax: Axes, th: float) -> None:
    """The obstacle wedge (obstacle angle th) and the dashed rays of S*; set the axes' limits first."""
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    big = 4.0 * max(abs(x0), abs(x1), abs(y0), abs(y1))
    wedge = [(0.0, 0.0)] + [(big * math.cos(a), big * math.sin(a)) for a in np.linspace(0.0, -th, 33)]
    ax.add_patch(Polygon(wedge, closed=True, facecolor=OBSTACLE_COLOUR, edgecolor="black", hatch="//",
                         linewidth=0.8, zorder=3))
    for ang in (math.pi - th, math.pi):
        ax.plot([0, big * math.cos(ang)], [0, big * math.sin(ang)], "--", color="black", linewidth=1.0,
                zorder=4)
    # Label S* on its bisector, 80% of the way from O to the edge of the view.
    d = np.array([math.cos(math.pi - th / 2), math.sin(math.pi - th / 2)])
    reach = min((lim - 0.0) / c for lim, c in ((x0, d[0]), (x1, d[0]), (y0, d[1]), (y1, d[1])) if lim * c > 0)
    ax.text(float(0.8 * reach * d[0]), float(0.8 * reach * d[1]), "S*", ha="center", va="center", fontsize=11, zorder=5,
            bbox={"boxstyle": "round", "facecolor": "white", "alpha": 0.7, "linewidth": 0})


def draw_dot(ax: Axes, point: Sequence[float] | np.ndarray, colour: str, label: str) -> None:
    ax.plot(*point, "o", color=colour, markersize=8, markeredgecolor="white", markeredgewidth=1.2, zorder=6,
            label=label)


def _image(ax: Axes, scene: CornerScene, values: np.ndarray, **kw: Any) -> AxesImage:
    n = int(scene.resolution)
    return ax.imshow(values.reshape(n, n), origin="lower", interpolation="nearest", zorder=1,
                     extent=(-scene.extent, scene.extent, -scene.extent, scene.extent), **kw)


def _time_map(ax: Axes, scene: CornerScene, grid: GridSolution) -> AxesImage:
    """Finite times through the colour map, infinite times light yellow; returns the mappable."""
    t = grid.time
    finite = np.isfinite(t)
    vmax = float(t[finite].max()) if finite.any() and t[finite].max() > 0 else 1.0
    _image(ax, scene, np.where(np.isinf(t), 1.0, np.nan),
           cmap=colors.ListedColormap([INF_COLOUR]), vmin=0, vmax=1)
    return _image(ax, scene, np.where(finite, t, np.nan), cmap=_TIME_CMAP, vmin=0.0, vmax=vmax)


def _time_legend(fig: Figure, extra: list) -> None:
    handles: list[Artist] = [Patch(facecolor=INF_COLOUR, edgecolor="0.5", label="T* = inf (pursuer wins)"),
               Patch(facecolor=_TIME_CMAP(0.0), edgecolor="0.5", label="T* = 0 (hidden)"),
               Patch(facecolor=OBSTACLE_COLOUR, hatch="//", label="obstacle")] + extra
    fig.legend(handles=handles, loc="outside lower center", ncol=len(handles), fontsize=8, frameon=False)


def describe(scene: CornerScene) -> str:
    return (f"wedge {math.degrees(scene.wedge_angle):g} deg, v_p = {scene.v_p:g}, v_e = {scene.v_e:g}")


def evader_partition_figure(scene: CornerScene, grid: GridSolution | None = None) -> Figure:
    """T* over pursuer start positions for the fixed evader."""
    grid = scene.evader_grid() if grid is None else grid
    return _partition_figure(scene, grid, "Evader-based partition: T* over pursuer starts", scene.evader,
                             EVADER_COLOUR, "evader")


def strategy_figure(scene: CornerScene, grid: GridSolution | None = None, *, quiver: bool = False) -> Figure:
    """The pursuer's optimal strategy over pursuer start positions (optionally with headings)."""
    grid = scene.evader_grid() if grid is None else grid
    what = "optimal initial headings" if quiver else "pursuer strategy partition"
    fig, ax = _scene_axes(scene, f"Evader-based {what}\n{describe(scene)}", width=7.6)
    _image(ax, scene, grid.code.astype(float), cmap=colors.ListedColormap(STRATEGY_COLOURS), vmin=-0.5,
           vmax=len(STRATEGIES) - 0.5, alpha=0.55 if quiver else 1.0)
    if quiver:
        _quiver(ax, scene, grid)
    draw_corner(ax, scene.wedge_angle)
    draw_dot(ax, scene.evader, EVADER_COLOUR, "evader")
    handles: list[Artist] = [Patch(facecolor=c, edgecolor="0.4", label=lab, hatch="//" if name == "obstacle" else None)
               for c, lab, name in zip(STRATEGY_COLOURS, STRATEGY_LABELS, STRATEGIES, strict=True)]
    handles.append(Line2D([], [], marker="o", color=EVADER_COLOUR, linestyle="", label="evader"))
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8, borderaxespad=0)
    return fig


def _quiver(ax, scene: CornerScene, grid: GridSolution, arrows: int = 24) -> None:
    n = int(scene.resolution)
    step = max(1, n // arrows)
    xs, pts = scene.cell_centres()
    sel = np.zeros((n, n), bool)
    sel[step // 2::step, step // 2::step] = True
    h = grid.heading
    keep = sel.ravel() & np.all(np.isfinite(h), axis=1) & (np.hypot(h[:, 0], h[:, 1]) > 0)
    ax.quiver(pts[keep, 0], pts[keep, 1], h[keep, 0], h[keep, 1], angles="xy", scale_units="xy",
              scale=1.0 / (0.75 * step * (xs[1] - xs[0])), width=0.004, color="black", zorder=2)


def pursuer_partition_figure(scene: CornerScene, grid: GridSolution | None = None) -> Figure:
    """T* over evader start positions for the fixed pursuer."""
    grid = scene.pursuer_grid() if grid is None else grid
    return _partition_figure(scene, grid, "Pursuer-based partition: T* over evader starts", scene.pursuer,
                             PURSUER_COLOUR, "pursuer")


def _partition_figure(scene: CornerScene, grid: GridSolution, title: str, fixed: Sequence[float] | np.ndarray, colour: str,
                      label: str) -> Figure:
    """T* over the grid's starts, with the fixed player (`label`) drawn at `fixed`."""
    fig, ax = _scene_axes(scene, f"{title}\n{describe(scene)}")
    im = _time_map(ax, scene, grid)
    fig.colorbar(im, ax=ax, label="guaranteed tracking time T* (s)")
    draw_corner(ax, scene.wedge_angle)
    draw_dot(ax, fixed, colour, label)
    _time_legend(fig, [Line2D([], [], marker="o", color=colour, linestyle="", label=label)])
    return fig
