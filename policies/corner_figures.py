"""Figures of the corner game (paper §III): partitions, vector field and example trajectories.

Frame: the solver's (see `vistrack.policies.corner`): the obstacle is the wedge with vertex at
the origin O between polar angles -theta_o and 0; free space runs counter-clockwise from the
+x axis; the star region S* = [pi - theta_o, pi] is bounded by the two dashed rays. Every
figure shows the view [-extent, extent]^2 around O, the obstacle as a filled hatched wedge,
the evader as a red dot and the pursuer as a blue dot.

The figures (`FIGURES`, written as ``corner_<name>.png`` by `write_figures`):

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
from pathlib import Path

import matplotlib as mpl
import numpy as np
from matplotlib import colors
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Patch, Polygon

from vistrack.policies import corner_geometry as geo
from vistrack.policies.corner import STRATEGIES, CornerSolution, GridSolution, solve, solve_grid, validate_parameters

FIGURES = ("evader_partition", "strategy", "vector_field", "pursuer_partition", "class1", "class2")
"""Figure names, in the order they are written."""

INF_COLOUR = "#fff59d"  # light yellow: infinite tracking time (the paper's pursuer-win colour)
OBSTACLE_COLOUR = "#2e3a59"  # dark blue, as in the paper
STRATEGY_COLOURS = ("#fff59d", "#a5d6a7", "#64b5f6", "#f06292", "#bdbdbd", OBSTACLE_COLOUR)
STRATEGY_LABELS = (
    "1 star: stay in S* (any motion)",
    "2 to_star: shortest path to S*",
    "3 class 1: straight line",
    "4 class 2: line, then ride l_t",
    "5 hidden: evader not visible",
    "6 obstacle",
)
EVADER_COLOUR, PURSUER_COLOUR = "#d62728", "#1f4fd6"
_TIME_CMAP = colors.ListedColormap(mpl.colormaps["viridis"](np.linspace(0.0, 0.85, 256)))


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
            raise ValueError(f"extent must be a finite number > 0, got {self.extent!r}")
        if int(self.resolution) != self.resolution or self.resolution < 2:
            raise ValueError(f"resolution must be an integer >= 2, got {self.resolution!r}")
        for name in ("evader", "pursuer"):
            self.check_point(getattr(self, name), name)

    def check_point(self, point: Sequence[float], name: str) -> np.ndarray:
        """`point` as an array; ValueError naming `name` if it is not finite, in the obstacle or out of view."""
        q = np.asarray(point, dtype=np.float64)
        if q.shape != (2,) or not np.all(np.isfinite(q)):
            raise ValueError(f"{name} must be two finite numbers (x, y), got {point!r}")
        if geo.in_obstacle(q, self.wedge_angle):
            raise ValueError(f"{name} {tuple(q.tolist())} is inside the obstacle "
                             f"(wedge of {math.degrees(self.wedge_angle):g} deg below the +x axis)")
        if np.max(np.abs(q)) > self.extent:
            raise ValueError(f"{name} {tuple(q.tolist())} is outside the view [-{self.extent:g}, {self.extent:g}]^2")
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
def _scene_axes(scene: CornerScene, title: str, width: float = 6.4) -> tuple[Figure, object]:
    fig = Figure(figsize=(width, 5.0), dpi=100, layout="constrained")
    ax = fig.add_subplot()
    ax.set_xlim(-scene.extent, scene.extent)
    ax.set_ylim(-scene.extent, scene.extent)
    ax.set_aspect("equal")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_title(title, fontsize=10)
    return fig, ax


def _draw_corner(ax, th: float) -> None:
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
    d = geo.unit(np.float64(math.pi - th / 2))
    reach = min((lim - 0.0) / c for lim, c in ((x0, d[0]), (x1, d[0]), (y0, d[1]), (y1, d[1])) if lim * c > 0)
    ax.text(*(0.8 * reach * d), "S*", ha="center", va="center", fontsize=11, zorder=5,
            bbox={"boxstyle": "round", "facecolor": "white", "alpha": 0.7, "linewidth": 0})


def _dot(ax, point: Sequence[float], colour: str, label: str) -> None:
    ax.plot(*point, "o", color=colour, markersize=8, markeredgecolor="white", markeredgewidth=1.2, zorder=6,
            label=label)


def _image(ax, scene: CornerScene, values: np.ndarray, **kw) -> object:
    n = int(scene.resolution)
    return ax.imshow(values.reshape(n, n), origin="lower", interpolation="nearest", zorder=1,
                     extent=(-scene.extent, scene.extent, -scene.extent, scene.extent), **kw)


def _time_map(ax, scene: CornerScene, grid: GridSolution) -> object:
    """Finite times through the colour map, infinite times light yellow; returns the mappable."""
    t = grid.time
    finite = np.isfinite(t)
    vmax = float(t[finite].max()) if finite.any() and t[finite].max() > 0 else 1.0
    _image(ax, scene, np.where(np.isinf(t), 1.0, np.nan),
           cmap=colors.ListedColormap([INF_COLOUR]), vmin=0, vmax=1)
    return _image(ax, scene, np.where(finite, t, np.nan), cmap=_TIME_CMAP, vmin=0.0, vmax=vmax)


def _time_legend(fig: Figure, extra: list) -> None:
    handles = [Patch(facecolor=INF_COLOUR, edgecolor="0.5", label="T* = inf (pursuer wins)"),
               Patch(facecolor=_TIME_CMAP(0.0), edgecolor="0.5", label="T* = 0 (hidden)"),
               Patch(facecolor=OBSTACLE_COLOUR, hatch="//", label="obstacle")] + extra
    fig.legend(handles=handles, loc="outside lower center", ncol=len(handles), fontsize=8, frameon=False)


def _params(scene: CornerScene) -> str:
    return (f"wedge {math.degrees(scene.wedge_angle):g} deg, v_p = {scene.v_p:g}, v_e = {scene.v_e:g}")


def evader_partition_figure(scene: CornerScene, grid: GridSolution | None = None) -> Figure:
    """T* over pursuer start positions for the fixed evader."""
    grid = scene.evader_grid() if grid is None else grid
    fig, ax = _scene_axes(scene, f"Evader-based partition: T* over pursuer starts\n{_params(scene)}")
    im = _time_map(ax, scene, grid)
    fig.colorbar(im, ax=ax, label="guaranteed tracking time T* (s)")
    _draw_corner(ax, scene.wedge_angle)
    _dot(ax, scene.evader, EVADER_COLOUR, "evader")
    _time_legend(fig, [Line2D([], [], marker="o", color=EVADER_COLOUR, linestyle="", label="evader")])
    return fig


def strategy_figure(scene: CornerScene, grid: GridSolution | None = None, *, quiver: bool = False) -> Figure:
    """The pursuer's optimal strategy over pursuer start positions (optionally with headings)."""
    grid = scene.evader_grid() if grid is None else grid
    what = "optimal initial headings" if quiver else "pursuer strategy partition"
    fig, ax = _scene_axes(scene, f"Evader-based {what}\n{_params(scene)}", width=7.6)
    _image(ax, scene, grid.code.astype(float), cmap=colors.ListedColormap(STRATEGY_COLOURS), vmin=-0.5,
           vmax=len(STRATEGIES) - 0.5, alpha=0.55 if quiver else 1.0)
    if quiver:
        _quiver(ax, scene, grid)
    _draw_corner(ax, scene.wedge_angle)
    _dot(ax, scene.evader, EVADER_COLOUR, "evader")
    handles = [Patch(facecolor=c, edgecolor="0.4", label=lab, hatch="//" if name == "obstacle" else None)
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
    fig, ax = _scene_axes(scene, f"Pursuer-based partition: T* over evader starts\n{_params(scene)}")
    im = _time_map(ax, scene, grid)
    fig.colorbar(im, ax=ax, label="guaranteed tracking time T* (s)")
    _draw_corner(ax, scene.wedge_angle)
    _dot(ax, scene.pursuer, PURSUER_COLOUR, "pursuer")
    _time_legend(fig, [Line2D([], [], marker="o", color=PURSUER_COLOUR, linestyle="", label="pursuer")])
    return fig


# ------------------------------------------------------------------------------------ trajectories
def tangent_angle(solution: CornerSolution, t: float | np.ndarray, wedge_angle: float, v_e: float) -> np.ndarray:
    """Polar angle of l_t, the tangent from O to the evader's disc that the pursuer must see past.

    For a pursuer starting in U it is the far tangent psi_e + alpha(t), capped at the far edge
    2 pi - theta_o; for one starting in L the mirror image, psi_e - alpha(t) floored at 0.
    """
    r_e, psi_e = (float(x) for x in geo.polar(solution.evader, wedge_angle))
    alpha = np.arcsin(np.clip(v_e * np.asarray(t, dtype=float) / r_e, 0.0, 1.0))
    _, psi_p = geo.polar(solution.pursuer, wedge_angle)
    if psi_p > math.pi:
        return np.maximum(psi_e - alpha, 0.0)
    return np.minimum(psi_e + alpha, 2 * math.pi - wedge_angle)


def tangency_curve(solution: CornerSolution, wedge_angle: float, v_e: float, n: int = 200) -> np.ndarray:
    """(m, 2) points traced by the disc's tangency point on l_t over [0, T*] (until it meets an edge)."""
    r_e, _ = geo.polar(solution.evader, wedge_angle)
    t = np.linspace(0.0, solution.time, n)
    ang = tangent_angle(solution, t, wedge_angle, v_e)
    _, psi_e = geo.polar(solution.evader, wedge_angle)
    free = np.abs(np.abs(ang - psi_e) - np.arcsin(np.clip(v_e * t / r_e, 0, 1))) < 1e-9  # not capped by an edge
    dist = np.sqrt(np.maximum(r_e**2 - (v_e * t) ** 2, 0.0))
    return (dist[:, None] * geo.unit(ang))[free]


def pick_example(scene: CornerScene, grid: GridSolution, strategy: str, candidates: int = 5) -> CornerSolution:
    """The clearest example of `strategy` ("class1" or "class2") on the evader-based grid.

    Among cells with a finite, positive T* of that class whose pursuer lies well inside the
    view, class 1 prefers the longest run (largest T*) and class 2 the most balanced stages
    (largest min(T1, T* - T1)). The best few are re-solved with the scalar `solve`, and the
    first on which it agrees about the class is returned.

    Raises:
        ValueError: if no cell of that class exists (name the speeds and the evader to change).
    """
    _, pts = scene.cell_centres()
    code = STRATEGIES.index(strategy)
    t = grid.time
    ok = (grid.code == code) & np.isfinite(t) & (t > 0) & (np.max(np.abs(pts), axis=1) < 0.85 * scene.extent)
    # Keep l_f clear of the edges: at T* the disc must not (nearly) touch the obstacle edges.
    r_e, psi_e = geo.polar(np.asarray(scene.evader, float), scene.wedge_angle)
    alpha_f = np.arcsin(np.clip(scene.v_e * np.where(ok, t, 0.0) / r_e, 0.0, 1.0))
    margin = math.radians(8.0)
    lower = geo.polar(pts, scene.wedge_angle)[1] > math.pi  # pursuer in L: the near tangent matters
    ok &= np.where(lower, psi_e - alpha_f > margin, psi_e + alpha_f < 2 * math.pi - scene.wedge_angle - margin)
    score = t if strategy == "class1" else np.minimum(grid.switch_time, t - grid.switch_time)
    order = np.argsort(-np.where(ok, score, -np.inf))[:candidates]
    for i in order[ok[order]]:
        sol = solve(pts[i], scene.evader, wedge_angle=scene.wedge_angle, v_p=scene.v_p, v_e=scene.v_e)
        if sol.strategy == strategy and math.isfinite(sol.time):
            return sol
    raise ValueError(f"no {strategy} start with a finite tracking time in view for evader {scene.evader} "
                     f"({_params(scene)}); choose other --ve/--evader or give the pursuer explicitly")


def _line_through_o(ax, angle: float, length: float, **kw) -> None:
    c, s = math.cos(angle), math.sin(angle)
    ax.plot([-length * c, length * c], [-length * s, length * s], **kw)


def on_terminal_line(solution: CornerSolution, ts: np.ndarray, wedge_angle: float, v_e: float,
                     tol: float = 1e-6) -> np.ndarray:
    """True where the pursuer at time t lies on the ray of l_t opposite the disc (riding l_t)."""
    q = np.array([solution.position(float(t)) for t in ts])
    psi = np.arctan2(q[:, 1], q[:, 0])
    diff = np.angle(np.exp(1j * (psi - tangent_angle(solution, ts, wedge_angle, v_e) - math.pi)))
    return (np.abs(diff) < tol) & (np.hypot(q[:, 0], q[:, 1]) > 0)


def trajectory_figure(scene: CornerScene, solution: CornerSolution) -> Figure:
    """One optimal pursuer trajectory with the evader's reachable disc and the terminal line l_f.

    Class 2 paths are split into stage 1 (0 to T1), the ride on l_t (the paper's stage 2) and,
    where the solver leaves l_t before the end (a straight exit), that exit run.
    """
    th, v_e = scene.wedge_angle, scene.v_e
    t_end = solution.time
    if not (math.isfinite(t_end) and t_end > 0):
        raise ValueError(f"the example needs a finite, positive tracking time, got {t_end} ({solution.strategy})")
    two = solution.strategy == "class2"
    title = "Class 2: stage 1 straight, stage 2 rides l_t" if two else "Class 1: straight line perpendicular to l_f"
    fig = Figure(figsize=(8.6, 5.0), dpi=100, layout="constrained")
    ax = fig.add_subplot()
    ax.set(xlabel="x", ylabel="y", aspect="equal")
    ax.set_title(f"{title}\n{_params(scene)}", fontsize=10)
    e0 = np.asarray(solution.evader)
    ts = np.linspace(0.0, t_end, 600)
    if two:
        ts = np.union1d(ts, [solution.switch_time])
    path = np.array([solution.position(float(t)) for t in ts])
    radius = v_e * t_end
    pts = np.vstack([path, e0 + radius, e0 - radius, [[0.0, 0.0]]])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    centre, half = (lo + hi) / 2, 0.58 * float(np.max(hi - lo))
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    span = 4 * (half + float(np.max(np.abs(centre))))
    _draw_corner(ax, th)
    ax.add_patch(Circle(tuple(e0), radius, facecolor=EVADER_COLOUR, alpha=0.15, edgecolor=EVADER_COLOUR,
                        linewidth=1.2, zorder=2, label=f"evader's reachable disc at T* = {t_end:.3g} s"))
    if two:
        t1 = solution.switch_time
        ax.add_patch(Circle(tuple(e0), v_e * t1, facecolor="none", edgecolor=EVADER_COLOUR, linestyle=":",
                            linewidth=1.2, zorder=2, label=f"disc at T1 = {t1:.3g} s"))
        stage1 = ts <= t1
        riding = ~stage1 & on_terminal_line(solution, ts, th, v_e)
        t_x = float(ts[~stage1 & ~riding][0]) if np.any(~stage1 & ~riding) else t_end
        ride = (ts >= t1) & (ts <= t_x)
        ax.plot(*path[stage1].T, color=PURSUER_COLOUR, linewidth=2.2, zorder=5,
                label=f"stage 1: straight, 0 to T1 = {t1:.3g} s")
        ax.plot(*path[ride].T, color="#ff8f00", linewidth=2.2, zorder=5,
                label=f"stage 2: ride l_t, T1 to {'T*' if t_x >= t_end else 't_x'} = {t_x:.3g} s")
        if t_x < t_end:
            ax.plot(*path[ts >= t_x].T, color="#2e7d32", linewidth=2.2, zorder=5,
                    label=f"exit: straight off l_t, t_x to T* = {t_end:.3g} s")
        _line_through_o(ax, float(tangent_angle(solution, t1, th, v_e)), span, color="0.35", linestyle=":",
                        linewidth=1.3, zorder=3, label="switching line l_T1")
        ax.plot(*tangency_curve(solution, th, v_e).T, color=EVADER_COLOUR, linewidth=1.3, zorder=4,
                label="tangency point of the disc on l_t")
        ax.plot(*solution.position(t1), "s", color=PURSUER_COLOUR, markersize=5, zorder=6)
    else:
        ax.plot(*path.T, color=PURSUER_COLOUR, linewidth=2.2, zorder=5,
                label=f"pursuer path, 0 to T* = {t_end:.3g} s")
    _line_through_o(ax, float(tangent_angle(solution, t_end, th, v_e)), span, color="black", linestyle="-.",
                    linewidth=1.3, zorder=3, label="terminal line l_f (at T*)")
    ax.plot(*path[-1], "o", markerfacecolor="white", markeredgecolor=PURSUER_COLOUR, markersize=7, zorder=6,
            label="pursuer at T*")
    _dot(ax, path[0], PURSUER_COLOUR, "pursuer start")
    _dot(ax, e0, EVADER_COLOUR, "evader start")
    fig.legend(loc="outside right upper", fontsize=8)
    return fig


# ------------------------------------------------------------------------------------------ writing
def write_figures(scene: CornerScene, out: str | Path, names: Sequence[str] = FIGURES, *,
                  class1_pursuer: Sequence[float] | None = None,
                  class2_pursuer: Sequence[float] | None = None) -> list[Path]:
    """Render the named figures into `out` as corner_<name>.png; returns the written paths.

    Args:
        scene: the game and the view.
        out: output folder (created if missing).
        names: a subset of FIGURES.
        class1_pursuer, class2_pursuer: pursuer starts of the example trajectories (against
            scene.evader); None searches the evader-based grid (`pick_example`).

    Raises:
        ValueError: an unknown figure name, a given pursuer whose solution is not of the
            figure's class, or no example of a class in view.
    """
    unknown = [n for n in names if n not in FIGURES]
    if unknown:
        raise ValueError(f"unknown figure name(s) {unknown}; choose from {', '.join(FIGURES)}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    grid = scene.evader_grid() if set(names) - {"pursuer_partition"} else None
    given = {"class1": class1_pursuer, "class2": class2_pursuer}
    written = []
    for name in FIGURES:
        if name not in names:
            continue
        if name == "evader_partition":
            fig = evader_partition_figure(scene, grid)
        elif name == "strategy":
            fig = strategy_figure(scene, grid)
        elif name == "vector_field":
            fig = strategy_figure(scene, grid, quiver=True)
        elif name == "pursuer_partition":
            fig = pursuer_partition_figure(scene)
        else:
            fig = trajectory_figure(scene, _example(scene, grid, name, given[name]))
        path = out / f"corner_{name}.png"
        fig.savefig(path, dpi=100)
        written.append(path)
    return written


def _example(scene: CornerScene, grid: GridSolution, strategy: str, pursuer: Sequence[float] | None):
    if pursuer is None:
        return pick_example(scene, grid, strategy)
    flag = f"{strategy}_pursuer"
    p = scene.check_point(pursuer, flag)
    sol = solve(p, scene.evader, wedge_angle=scene.wedge_angle, v_p=scene.v_p, v_e=scene.v_e)
    if sol.strategy != strategy or not (math.isfinite(sol.time) and sol.time > 0):
        raise ValueError(f"{flag} {tuple(p.tolist())} against evader {scene.evader} is a {sol.strategy} start "
                         f"with T* = {sol.time:g}, not a {strategy} start with a finite time")
    return sol
