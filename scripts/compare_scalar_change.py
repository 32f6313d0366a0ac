"""How much the scalar env's episodes moved with release-independent contact (a one-off check).

Plays the same seeded line-ups twice through `vistrack.policies.play.play`: with the env as it is,
and with the env as it was before (the pymunk-only world of `tests/envs/pymunk_world.py`, the
action norm by `math.hypot`, the corner order by numpy's default argsort), and compares every
episode: outcome, length, start and the largest position difference along the trajectory. Run on
pymunk >= 7.4 (where the former world is right).

    python scripts/compare_scalar_change.py --seeds 6
"""

from __future__ import annotations

import argparse
import contextlib
import math
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))


def legacy_clip(ax: float, ay: float, speed: float) -> tuple[float, float]:
    norm = math.hypot(ax, ay)
    k = speed / (norm if norm > 1.0 else 1.0)
    return ax * k, ay * k


@contextlib.contextmanager
def legacy_env():
    """The env of the commit before this change, patched in place."""
    from tests.envs.pymunk_world import World as PymunkWorld
    from vistrack.envs import observation, tracking

    unstable = SimpleNamespace(**{k: getattr(np, k) for k in dir(np) if not k.startswith("__")})
    unstable.argsort = lambda a, axis=-1, kind=None: np.argsort(a, axis=axis)
    saved = tracking.World, tracking.clip_command, observation.np
    tracking.World, tracking.clip_command, observation.np = PymunkWorld, legacy_clip, unstable
    try:
        yield
    finally:
        tracking.World, tracking.clip_command, observation.np = saved


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=6)
    parser.add_argument("--maps", nargs="+", default=["corner", "pillars", "office"])
    parser.add_argument("--pursuers", nargs="+", default=["corner", "field-time", "greedy", "random"])
    parser.add_argument("--evaders", nargs="+", default=["tangent", "to-corner", "random"])
    args = parser.parse_args()
    from vistrack.policies.play import play

    episodes = same = 0
    worst = 0.0
    changed = []
    for m in args.maps:
        for p in args.pursuers:
            for e in args.evaders:
                lineup = {"pursuer_0": p, "evader_0": e}
                kw = {"env_kwargs": {"map": m, "max_cycles": 400}, "record": True}
                new = list(play(lineup, range(args.seeds), **kw))
                with legacy_env():
                    old = list(play(lineup, range(args.seeds), **kw))
                for a, b in zip(new, old, strict=True):
                    episodes += 1
                    n = min(a.steps, b.steps) + 1
                    d = max(float(np.abs(a.trajectory[k][:n] - b.trajectory[k][:n]).max()) for k in a.trajectory)
                    worst = max(worst, d)
                    if (a.steps, a.winner) == (b.steps, b.winner) and d == 0.0:
                        same += 1
                    elif (a.steps, a.winner) != (b.steps, b.winner):
                        changed.append(f"{m} {p} vs {e} seed {a.seed}: {b.winner} after {b.steps} -> "
                                       f"{a.winner} after {a.steps}")
    print(f"{episodes} episodes; identical trajectories: {same}; largest position difference {worst:.3g} m; "
          f"outcome or length changed: {len(changed)}")
    for line in changed:
        print("  " + line)


if __name__ == "__main__":
    main()
