"""`vistrack stress`: the corner pursuer's guarantee against an evader from many seeded starts.

Thin CLI over `vistrack.baselines.evaluation.stress` (definitions of violation, ratio, starts there).
Episodes stream: a tqdm bar on stderr, each violation printed as it happens, then the
summary (one JSON object with --json).
"""

from __future__ import annotations

import argparse
import json
import sys

HELP = "stress-test the corner pursuer's guarantee T* against an evader (corner map)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--map", default="corner", choices=["corner"],
                        help="the map: the guarantee is the corner game's (default: %(default)s)")
    parser.add_argument("--wedge-deg", type=float, default=90.0,
                        help="obstacle angle theta_o in degrees, in (0, 180) (default: %(default)s)")
    parser.add_argument("--speed-ratio", type=float, default=0.8,
                        help="v_e / v_p, > 0 (default: %(default)s)")
    parser.add_argument("--evader", default="tangent",
                        help="evader policy: a registry name (see `vistrack policies`) or a model .zip "
                             "(default: %(default)s)")
    parser.add_argument("--episodes", type=int, default=500, help="seeded starts (default: %(default)s)")
    parser.add_argument("--seed", type=int, default=0, help="first seed (default: %(default)s)")
    parser.add_argument("--dt", type=float, default=0.05, help="control period in s (default: %(default)s)")
    parser.add_argument("--radius", type=float, default=0.1, help="agent radius in m (default: %(default)s)")
    parser.add_argument("--vp", type=float, default=1.0, help="pursuer speed in m/s (default: %(default)s)")
    parser.add_argument("--starts", default="finite", choices=["finite", "env"],
                        help="finite: starts with finite T* only; env: the env's random starts as they "
                             "are (default: %(default)s)")
    parser.add_argument("--horizon", type=float, default=2.0,
                        help="episode length in units of R_e / v_e, >= 1 (default: %(default)s)")
    parser.add_argument("--pursuer", default="corner",
                        help="pursuer under test; the guarantee is the 'corner' pursuer's, others are "
                             "measured against the same T* (default: %(default)s)")
    parser.add_argument("--keep-unrealisable", action="store_true",
                        help="keep starts whose optimal plan runs into the arena's walls or the "
                             "vertex (outside the corner game's model) instead of redrawing them")
    parser.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from vistrack.baselines.evaluation.stress import StressConfig, StressSummary, run_stress
    from vistrack.policies.registry import make

    cfg = StressConfig(wedge_deg=args.wedge_deg, speed_ratio=args.speed_ratio, evader=args.evader,
                       episodes=args.episodes, seed=args.seed, dt=args.dt, radius=args.radius,
                       v_p=args.vp, horizon_factor=args.horizon, starts=args.starts,
                       pursuer=args.pursuer, realisable_only=not args.keep_unrealisable)
    make(cfg.pursuer, "pursuer_0")  # unknown names fail here, before any episode
    make(cfg.evader, "evader_0")
    summary = StressSummary(cfg)
    bar = tqdm(total=cfg.episodes, desc=f"stress {cfg.evader}", unit="ep", file=sys.stderr,
               disable=args.no_progress, dynamic_ncols=True)
    with bar:
        for ep in run_stress(cfg):
            summary.add(ep)
            bar.update(1)
            bar.set_postfix(violations=summary.violations, refresh=False)
            if ep.violation:
                bar.write(f"VIOLATION seed {ep.seed}: LOS broken at {ep.escape_time:.3f} s < T* - 2 dt = "
                          f"{ep.t_star - 2 * cfg.dt:.3f} s ({ep.strategy}, start {ep.start})", file=sys.stderr)
    report = summary.to_dict()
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
        f"  pursuer wins    {r['pursuer_wins']}",
        f"  redrawn starts  {r['unrealisable']}   (optimal plan leaves the arena or grazes the obstacle)",
        f"  solver errors   {r['solver_errors']}   (the corner solver raised: a solver bug)",
    ]
    if r["violation_seeds"]:
        lines.append(f"  violation seeds {r['violation_seeds']}")
    return "\n".join(lines)
