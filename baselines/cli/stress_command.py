"""`vistrack stress`: the corner pursuer's guarantee against an evader from many seeded starts.

Thin CLI over `vistrack.baselines.evaluation.stress` (definitions of violation, ratio, starts there).
Episodes stream: a tqdm bar on stderr, each violation printed as it happens, then the
summary (one JSON object with --json), with the run's wall time (`wall_s`: drawing the starts
and playing them).
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass
from typing import Annotated, Literal

import tyro

from vistrack.baselines.evaluation.stress import StressConfig

HELP = "stress-test the corner pursuer's guarantee T* against an evader (corner map)"


@dataclass(frozen=True)
class Args:
    """Stress-test the corner pursuer's guarantee T* against an evader from many seeded starts."""

    config: Annotated[StressConfig, tyro.conf.arg(name="")] = StressConfig()
    map: Literal["corner"] = "corner"
    """the map: the guarantee is the corner game's"""
    json: bool = False
    """print the summary as one JSON object"""
    progress: bool = True
    """show a progress bar"""
    batch: bool = True
    """play the starts as batches of worlds, each with its own horizon (the same episodes and summary
    as --no-batch, which plays them one by one in the scalar env)"""


def run(args: Args) -> int:
    import time

    from tqdm import tqdm

    from vistrack.baselines.evaluation.stress import StressSummary, run_stress
    from vistrack.policies.registry import make

    cfg = args.config
    make(cfg.pursuer, "pursuer_0")  # unknown names fail here, before any episode
    make(cfg.evader, "evader_0")
    summary = StressSummary(cfg)
    started = time.perf_counter()
    bar = tqdm(total=cfg.episodes, desc=f"stress {cfg.evader}", unit="ep", file=sys.stderr,
               disable=not args.progress, dynamic_ncols=True)
    with bar:
        for ep in run_stress(cfg, batch=args.batch):
            summary.add(ep)
            bar.update(1)
            bar.set_postfix(violations=summary.violations, refresh=False)
            if ep.violation:
                bar.write(f"VIOLATION seed {ep.seed}: LOS broken at {ep.escape_time:.3f} s < T* - 2 dt = "
                          f"{ep.t_star - 2 * cfg.dt:.3f} s ({ep.strategy}, start {ep.start})", file=sys.stderr)
    report = {**summary.to_dict(), "wall_s": round(time.perf_counter() - started, 3), "batch": args.batch}
    if args.json:
        print(json.dumps(report))
    else:
        print(_text(report))
    return 0


def _text(r: dict) -> str:
    def f(x: float | None) -> str:
        return "inf (no escape)" if x is None else f"{x:.4f}"

    lines = [
        (f"stress: {r['pursuer']} pursuer vs {r['evader']} | wedge {r['wedge_deg']:g} deg, "
         f"v_e/v_p {r['speed_ratio']:g}, dt {r['dt']:g} s, radius {r['radius']:g} m, starts {r['starts']}"),
        f"  episodes        {r['episodes']}",
        f"  violations      {r['violations']}   (LOS broken before T* - 2 dt)",
        f"  early escapes   {r['early']}   (LOS broken before T*)",
        f"  finite T*       {r['finite_t_star']}",
        f"  min ratio       {f(r['min_ratio'])}   (escape time / T*)",
        f"  median ratio    {f(r['median_ratio'])}",
        (f"  ratio p10/25/75/90  {f(r['ratio_p10'])} / {f(r['ratio_p25'])} / {f(r['ratio_p75'])} / "
         f"{f(r['ratio_p90'])}"),
        f"  escaped by 1.1 T*   {'-' if r['escaped_within_1.1'] is None else format(r['escaped_within_1.1'], '.1%')}",
        f"  pursuer wins    {r['pursuer_wins']}",
        f"  redrawn starts  {r['unrealisable']}   (optimal plan leaves the arena or grazes the obstacle)",
        f"  solver errors   {r['solver_errors']}   (the corner solver raised: a solver bug)",
        f"  wall time       {r['wall_s']:.1f} s   ({'on the batch' if r['batch'] else 'scalar env, one by one'})",
    ]
    if r["violation_seeds"]:
        lines.append(f"  violation seeds {r['violation_seeds']}")
    return "\n".join(lines)
