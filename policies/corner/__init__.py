"""vistrack.policies.corner: the corner game of paper §III, solved (see `solver` for the frame).

    from vistrack.policies.corner import solve, solve_grid, Corner
    s = solve((-1.0, -3.0), (0.4, 2.5), wedge_angle=math.pi / 2, v_p=1.0, v_e=0.8)

Modules: `geometry` (the frame, polar angles, the terminal-line constraint, validation),
`solver` (`solve`: every case for one start, `Corner` to map any convex polygon corner into the
frame), `class2` (class 2's switching-time roots, ride and exit), `grid` and `grid_ride`
(`solve_grid`: the same answers vectorised over many starts), `visibility` (exact line of sight
along straight runs, shared by both solvers), `table` (the tabulated game the
pursuit fields and the tangent evader look up). Pure maths: no env, no drawing (the figures
are in `vistrack.baselines.figures`); the policies built on it (`corner_pursuer`, `fields`,
`evaders`) live beside this package.
"""

from vistrack.policies.corner.solver import (
    STRATEGIES,
    Corner,
    CornerSolution,
    GridSolution,
    solve,
    solve_grid,
)

__all__ = ["STRATEGIES", "Corner", "CornerSolution", "GridSolution", "solve", "solve_grid"]
