"""Writes the corner-game figures (`vistrack partition`): the partitions of
`corner_partition` and the example trajectories of `corner_examples`, as corner_<name>.png.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from vistrack.baselines.figures.corner_examples import example_solution, pick_example, trajectory_figure
from vistrack.baselines.figures.corner_partition import (
    FIGURES,
    CornerScene,
    evader_partition_figure,
    pursuer_partition_figure,
    strategy_figure,
)
from vistrack.envs.errors import InputError


def write_figures(scene: CornerScene, out: str | Path, names: Sequence[str] = FIGURES, *,
                  class1_pursuer: Sequence[float] | None = None, class2_pursuer: Sequence[float] | None = None,
                  skip_missing_examples: bool = False) -> tuple[list[Path], dict[str, str]]:
    """Render the named figures into `out` as corner_<name>.png.

    Args:
        scene: the game and the view.
        out: output folder (created if missing).
        names: a subset of FIGURES.
        class1_pursuer, class2_pursuer: pursuer starts of the example trajectories (against
            scene.evader); None searches the evader-based grid (`pick_example`).
        skip_missing_examples: when no example of a class exists in view, skip that figure
            (and say why in the second return value) instead of raising.

    Returns:
        (written paths, {skipped figure name: reason}).

    Raises:
        ValueError: an unknown figure name, a given pursuer whose solution is not of the
            figure's class, or (unless skipped) no example of a class in view. Nothing is
            written then.
    """
    unknown = [n for n in names if n not in FIGURES]
    if unknown:
        raise InputError(f"unknown figure name(s) {unknown}; choose from {', '.join(FIGURES)}")
    grid = scene.evader_grid() if set(names) - {"pursuer_partition"} else None
    given = {"class1": class1_pursuer, "class2": class2_pursuer}
    examples, skipped = _examples(scene, grid, names, given, skip_missing_examples)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name in FIGURES:
        if name not in names or name in skipped:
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
            fig = trajectory_figure(scene, examples[name])
        path = out / f"corner_{name}.png"
        fig.savefig(path, dpi=100)
        written.append(path)
    return written, skipped


def _examples(scene: CornerScene, grid: Any, names: Sequence[str], given: dict[str, Sequence[float] | None],
              skip_missing: bool) -> tuple[dict[str, Any], dict[str, str]]:
    """The class-1 and class-2 example solutions asked for, and the skipped ones with the reason."""
    examples, skipped = {}, {}
    for name in ("class1", "class2"):
        if name not in names:
            continue
        if given[name] is not None or not skip_missing:
            examples[name] = example_solution(scene, grid, name, given[name])
            continue
        try:
            examples[name] = pick_example(scene, grid, name)
        except InputError as exc:
            skipped[name] = str(exc)
    return examples, skipped
