"""Example trajectories of the corner game: class 1 and class 2 (paper Figs. optimal, findT1, case2path).

Frame and drawing conventions: those of `vistrack.baselines.figures.corner_partition` (obstacle wedge
between polar angles -theta_o and 0, S* = [pi - theta_o, pi] between the dashed rays, evader
red, pursuer blue). For a pursuer starting in U the terminal line l_t is the evader disc's far
tangent from O (polar angle psi_e + alpha(t), alpha = asin(v_e t / R_e)); for one in L the
mirror image (psi_e - alpha(t)); the pursuer rides the opposite ray of l_t. l_T1 is l_t at the
switching time T1, l_f at the tracking time T*.

Only `vistrack.baselines.figures.corner_figures.write_figures` (the `vistrack partition` command)
imports this module.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from vistrack.baselines.figures.corner_partition import (
    EVADER_COLOUR,
    PURSUER_COLOUR,
    CornerScene,
    describe,
    draw_corner,
    draw_dot,
)
from vistrack.envs.errors import InputError
from vistrack.policies.corner import STRATEGIES, CornerSolution, GridSolution, solve
from vistrack.policies.corner import geometry as geo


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


def pick_example(scene: CornerScene, grid: GridSolution, strategy: str, candidates: int = 3) -> CornerSolution:
    """The clearest example of `strategy` ("class1" or "class2") on the evader-based grid.

    Cells qualify with a finite, positive T* of that class, the pursuer well inside the view and
    l_f at least 12 (class 1) or 6 (class 2) degrees from the obstacle's edges. Class 1 prefers
    the longest run (largest T*), class 2 the longest time after the switch (largest T* - T1,
    with T1 >= T*/5). Up to `candidates` cells (for class 2 spread over the best quarter) are
    re-solved with the scalar `solve`, which gives the whole path; of those that agree about the
    class, class 1 keeps the first and class 2 the one with the longest ride on l_t.

    Raises:
        ValueError: if no qualifying cell exists (change the speeds or the evader).
    """
    _, pts = scene.cell_centres()
    t = grid.time
    ok = (grid.code == STRATEGIES.index(strategy)) & np.isfinite(t) & (t > 0)
    ok &= np.max(np.abs(pts), axis=1) < 0.85 * scene.extent
    r_e, psi_e = geo.polar(np.asarray(scene.evader, float), scene.wedge_angle)
    alpha_f = np.arcsin(np.clip(scene.v_e * np.where(ok, t, 0.0) / r_e, 0.0, 1.0))
    margin = math.radians(12.0 if strategy == "class1" else 6.0)
    lower = geo.polar(pts, scene.wedge_angle)[1] > math.pi  # pursuer in L: the near tangent matters
    ok &= np.where(lower, psi_e - alpha_f > margin, psi_e + alpha_f < 2 * math.pi - scene.wedge_angle - margin)
    if strategy == "class2":  # a visible stage 1, then the longest time after the switch
        ok &= grid.switch_time >= 0.2 * t
    score = t if strategy == "class1" else t - grid.switch_time
    order = np.argsort(-np.where(ok, score, -np.inf))[: int(ok.sum())]
    if strategy == "class2" and len(order):  # spread the candidates over the upper quarter of the scores
        order = order[np.unique(np.linspace(0, len(order) // 4, candidates).astype(int))]
    best, best_ride = None, -math.inf
    for i in order[:candidates]:
        sol = solve(pts[i], scene.evader, wedge_angle=scene.wedge_angle, v_p=scene.v_p, v_e=scene.v_e)
        if sol.strategy != strategy or not math.isfinite(sol.time):
            continue
        if strategy == "class1":
            return sol
        ts = np.linspace(sol.switch_time, sol.time, 200)
        ride = float(np.mean(on_terminal_line(sol, ts, scene.wedge_angle, scene.v_e))) * (sol.time - sol.switch_time)
        if ride > best_ride:
            best, best_ride = sol, ride
    if best is None:
        e = scene.evader
        raise InputError(f"no {strategy} start with a finite tracking time in view for the evader at "
                         f"({e[0]:.3g}, {e[1]:.3g}) ({describe(scene)}); choose another evader or speeds, "
                         f"or give the example's pursuer")
    return best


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
        raise InputError(f"the example needs a finite, positive tracking time, got {t_end} ({solution.strategy})")
    two = solution.strategy == "class2"
    title = "Class 2: stage 1 straight, stage 2 rides l_t" if two else "Class 1: straight line perpendicular to l_f"
    fig = Figure(figsize=(8.6, 5.0), dpi=100, layout="constrained")
    ax = fig.add_subplot()
    ax.set(xlabel="x", ylabel="y", aspect="equal")
    ax.set_title(f"{title}\n{describe(scene)}", fontsize=10)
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
    draw_corner(ax, th)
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
    draw_dot(ax, path[0], PURSUER_COLOUR, "pursuer start")
    draw_dot(ax, e0, EVADER_COLOUR, "evader start")
    fig.legend(loc="outside right upper", fontsize=8)
    return fig


def example_solution(scene: CornerScene, grid: GridSolution, strategy: str,
                     pursuer: Sequence[float] | None) -> CornerSolution:
    """The example of `strategy` to draw: `pursuer`'s solution (checked to be of that class) or `pick_example`."""
    if pursuer is None:
        return pick_example(scene, grid, strategy)
    flag = f"{strategy}_pursuer"
    p = scene.check_point(pursuer, flag)
    sol = solve(p, scene.evader, wedge_angle=scene.wedge_angle, v_p=scene.v_p, v_e=scene.v_e)
    if sol.strategy != strategy or not (math.isfinite(sol.time) and sol.time > 0):
        raise InputError(f"{flag} {tuple(p.tolist())} against evader {scene.evader} is a {sol.strategy} start "
                         f"with T* = {sol.time:g}, not a {strategy} start with a finite time")
    return sol
