"""Where corner-map escapes lose time against T*: per-start escape times of several evaders.

    python scripts/corner_diagnose.py --evaders ppo-evader-corner adversary tangent adversary@4 --out runs/diag
    python scripts/corner_diagnose.py --out runs/diag --table-only            # re-read the finished evaders
    python scripts/corner_diagnose.py --out runs/diag --plot-seeds 3 17 42    # trajectories on these starts
    python scripts/corner_diagnose.py --evaders tangent --radius 0.01 --episodes 120 --out runs/diag-r0.01

The setting of #12's corner goal (`scripts/corner_goal.py`: 90 deg, v_e/v_p = 0.8, the 300
finite-T* stress starts, seeds 0-299, the analytic corner pursuer). Every evader plays the same
starts (`vistrack.baselines.evaluation.stress.run_stress`); ``NAME@K`` is NAME holding each of its
actions for K env steps (K = 4 is a learned evader's action repeat: it decides every 0.2 s), so the
cost of deciding less often can be measured on the adversary itself. Per evader the episodes go to
``OUT/NAME.jsonl`` (seed, T*, the start's optimal strategy, escape time, the evader's distance to the
corner R_e); a finished evader is read, not replayed. The table gives per evader the escapes, the
median escape/T* and the median excess escape - T* in s, the same per strategy class of the start,
and "best of all": per start the least ratio any listed evader reached (what is attainable on these
starts by the evaders we have). ``OUT/ratio_vs_tstar.png`` draws escape/T* against T*;
``--plot-seeds`` draws the episodes of the first two evaders on those starts (``OUT/paths.png``).
``--radius`` sets the agents' radius (default the game's 0.1 m): T* is the point game's value, and
a smaller disc shows how much of the gap to it the disc accounts for (use another ``--out``).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

GOAL = dict(starts="finite", wedge_deg=90.0, speed_ratio=0.8)


class Held:
    """A policy that repeats each action of `inner` for `k` steps (a learned evader's action repeat)."""

    def __init__(self, inner: Any, k: int) -> None:
        self.inner, self.k, self.n, self.held = inner, k, 0, None
        self.agent = getattr(inner, "agent", "evader_0")

    def reset(self, seed: int | None = None) -> None:
        self.inner.reset(seed)
        self.n, self.held = 0, None

    def act(self, obs: np.ndarray, state: Any) -> np.ndarray:
        if self.held is None or self.n % self.k == 0:
            self.held = np.asarray(self.inner.act(obs, state), dtype=np.float32)
        self.n += 1
        return self.held


def register_held(name: str) -> None:
    """Register ``BASE@K`` as BASE held for K steps (a no-op for a plain name)."""
    if "@" not in name:
        return
    from vistrack.policies.registry import make, register

    base, k = name.rsplit("@", 1)
    if not k.isdigit() or int(k) < 1:
        raise ValueError(f"{name!r}: the number of steps after '@' must be a positive integer, got {k!r}")
    register(name, "evader", lambda agent, **kw: Held(make(base, agent, **kw), int(k)),
             f"{base}, each action held for {k} steps", "analytic")


def _config(evader: str, episodes: int, seed: int = 0, radius: float | None = None) -> Any:
    from vistrack.baselines.evaluation.stress import StressConfig
    from vistrack.envs.params import GameParams

    game = GameParams() if radius is None else GameParams(radius=radius)
    return StressConfig(game=game, evader=evader, episodes=episodes, seed=seed, **GOAL)


def measure(name: str, out: Path, episodes: int, radius: float | None = None) -> list[dict[str, Any]]:
    """The per-start episodes of `name` (read from ``OUT/NAME.jsonl`` when finished)."""
    from tqdm import tqdm

    from vistrack.baselines.evaluation.stress import run_stress

    path = out / f"{Path(name).stem}.jsonl"
    if path.is_file() and len(path.read_text().splitlines()) == episodes:
        return [json.loads(x) for x in path.read_text().splitlines()]
    rows = []
    cfg = _config(name, episodes, radius=radius)
    for ep in tqdm(run_stress(cfg), total=episodes, desc=name, file=sys.stderr, dynamic_ncols=True):
        rows.append({"seed": ep.seed, "t_star": ep.t_star, "strategy": ep.strategy, "escape": ep.escape_time,
                     "r_e": float(np.hypot(*ep.start["evader_0"])), "violation": ep.violation})
    path.write_text("".join(json.dumps(r) + "\n" for r in rows))
    return rows


def _stats(rows: list[dict[str, Any]]) -> str:
    esc = [r for r in rows if math.isfinite(r["escape"])]
    if not esc:
        return f"0/{len(rows)} | – | –"
    ratio = np.median([r["escape"] / r["t_star"] for r in esc])
    excess = np.median([r["escape"] - r["t_star"] for r in esc])
    return f"{len(esc)}/{len(rows)} | {ratio:.3f} | {excess:.2f} s"


def table(results: dict[str, list[dict[str, Any]]]) -> str:
    """Per evader (and per strategy class of the start): escapes, median ratio, median excess."""
    classes = sorted({r["strategy"] for rows in results.values() for r in rows})
    lines = ["| evader | start class | escapes | median escape/T* | median escape - T* |", "|---|---|---|---|---|"]
    for name, rows in results.items():
        lines.append(f"| `{name}` | all | {_stats(rows)} |")
        for c in classes:
            lines.append(f"| | {c} | {_stats([r for r in rows if r['strategy'] == c])} |")
    seeds = [r["seed"] for r in next(iter(results.values()))]
    best = [min(rows[i]["escape"] for rows in results.values()) for i in range(len(seeds))]
    t_star = [r["t_star"] for r in next(iter(results.values()))]
    fin = [b / t for b, t in zip(best, t_star, strict=True) if math.isfinite(b)]
    lines.append(f"| best of all | all | {len(fin)}/{len(seeds)} | {np.median(fin):.3f} | – |")
    return "\n".join(lines)


def plot_ratios(results: dict[str, list[dict[str, Any]]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5))
    for name, rows in results.items():
        esc = [r for r in rows if math.isfinite(r["escape"])]
        ax.scatter([r["t_star"] for r in esc], [r["escape"] / r["t_star"] for r in esc], s=9, alpha=0.6,
                   label=f"{name} ({len(esc)} escapes)")
    ax.axhline(1.05, color="k", lw=0.8, ls="--", label="goal median 1.05")
    ax.set(xlabel="T* (s)", ylabel="escape time / T*", ylim=(0.98, 1.6),
           title="corner map 90 deg, v_e/v_p = 0.8: finite-T* stress starts")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def episode_path(evader: str, seed: int, radius: float | None = None) -> tuple[np.ndarray, np.ndarray, float, float]:
    """The pursuer's and evader's positions over one stress episode (its start and horizon)."""
    from vistrack.baselines.evaluation.stress import draw_start, horizon_steps
    from vistrack.envs.tracking import TrackingEnv
    from vistrack.policies.registry import make

    cfg = _config(evader, 1, seed, radius)
    sampler = TrackingEnv(**cfg.env_kwargs())
    start, sol, _, _ = draw_start(sampler, seed, cfg)
    env = TrackingEnv(**{**cfg.env_kwargs(), "max_cycles": horizon_steps(cfg, start)})
    obs, _ = env.reset(seed=seed, options={"pursuer": start["pursuer_0"], "evader": start["evader_0"]})
    pols = {"pursuer_0": make("corner", "pursuer_0"), "evader_0": make(evader, "evader_0")}
    for p in pols.values():
        p.reset(seed)
    ps, es = [start["pursuer_0"]], [start["evader_0"]]
    t = math.inf
    while env.agents:
        state = env.world_state()
        obs, _, term, _, info = env.step({a: pols[a].act(obs[a], state) for a in env.agents})
        w = env.world_state()
        ps.append(tuple(w.positions["pursuer_0"]))
        es.append(tuple(w.positions["evader_0"]))
        if any(term.values()):
            t = (len(es) - 1) * cfg.dt  # the steps played (the stress test's escape time)
    return np.array(ps), np.array(es), float(sol.time), t


def plot_paths(evaders: list[str], seeds: list[int], path: Path, radius: float | None = None) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(seeds), figsize=(4.2 * len(seeds), 4.2), squeeze=False)
    for ax, seed in zip(axes[0], seeds, strict=True):
        ax.fill([0, 10, 10, 0], [0, 0, -10, -10], color="0.8")  # the wedge (90 deg: the 4th quadrant)
        for evader, color in zip(evaders, ("C0", "C3", "C2"), strict=False):
            ps, es, t_star, t = episode_path(evader, seed, radius)
            ax.plot(es[:, 0], es[:, 1], color=color, label=f"{evader}: {t / t_star:.3f} T*")
            ax.plot(ps[:, 0], ps[:, 1], color=color, ls=":", lw=1)
        ax.plot(*es[0], "ko", ms=4)
        ax.plot(*ps[0], "ks", ms=4)
        ax.set(title=f"seed {seed}, T* = {t_star:.2f} s", aspect="equal")
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--evaders", nargs="+", default=["ppo-evader-corner", "adversary", "tangent", "adversary@4"])
    parser.add_argument("--episodes", type=int, default=300)
    parser.add_argument("--out", required=True)
    parser.add_argument("--plot-seeds", nargs="*", type=int, default=[])
    parser.add_argument("--radius", type=float, default=None, help="the agents' radius in m (default: the game's)")
    args = parser.parse_args(argv)
    from vistrack.baselines.sb3.adapters import use_one_torch_thread

    use_one_torch_thread()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for name in args.evaders:
        register_held(name)
    results = {name: measure(name, out, args.episodes, args.radius) for name in args.evaders}
    text = table(results)
    print(text)
    (out / "table.md").write_text(text + "\n")
    plot_ratios(results, out / "ratio_vs_tstar.png")
    if args.plot_seeds:
        plot_paths(args.evaders[:2], args.plot_seeds, out / "paths.png", args.radius)
    return 0


if __name__ == "__main__":
    sys.exit(main())
