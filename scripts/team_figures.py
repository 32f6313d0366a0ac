"""README figures of the team game: a GIF of a coordinated pair against `to-corner` (beside the
independent pair from the same start) and the heatmap of the team matchups of `scripts/team_goals.py`.

The GIF's episode: pillars 2 x 1, the first seed (of the measured ones in `--goals`) where the
coordinated pair kept `to-corner` in sight to the end and two independent field-time pursuers
lost it from the same start (the seed and both outcomes are in the captions); with no such seed,
the first where the coordinated pair kept it.

    python scripts/team_figures.py --goals runs/team_goals.jsonl --out docs/figures
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np


def pick_seed(rows: list[dict], setting: str = "pillars 2x1") -> int:
    team = next(r for r in rows if r["setting"] == setting and r["pursuers"] == "team-field-time"
                and r["evader"] == "to-corner")
    indep = next(r for r in rows if r["setting"] == setting and r["pursuers"] == "field-time x2"
                 and r["evader"] == "to-corner")
    both = [s for s, (a, b) in enumerate(zip(team["still"], indep["still"], strict=True)) if a == 1 and b == 0]
    return both[0] if both else int(np.flatnonzero(np.array(team["still"]) == 1)[0])


def gif(seed: int, pursuer: str, out: Path) -> str:
    from vistrack.baselines.figures.episode_gif import replay, write_gif
    from vistrack.envs import TrackingEnv

    kwargs = {"map": "pillars", "n_pursuers": 2}
    env = TrackingEnv(**kwargs)
    env.reset(seed=seed)
    start = {a: tuple(v) for a, v in env.world_state().positions.items()}
    row = {"seed": seed, "start": start, "steps": -1, "winner": "none"}
    rep = replay(row, kwargs, {"pursuer_0": pursuer, "pursuer_1": pursuer, "evader_0": "to-corner"})
    what = "kept 30 s" if rep.winner == "pursuer" else f"lost at {rep.steps * 0.05:.1f} s"
    cap = caption(seed, pursuer, what)
    write_gif(rep, env.map, out, caption=cap, width=WIDTH, max_frames=60)
    return cap


WIDTH = 300
"""px: the GIFs' width (the README shows three figures side by side)."""


def caption(seed: int, pursuer: str, what: str, width: int = WIDTH) -> str:
    """The most informative caption that fits on one line of a `width`-px GIF (`episode_gif.wrap`
    breaks a longer one at spaces, which left a lone "s" on a second line)."""
    from vistrack.baselines.figures.episode_gif import wrap

    forms = [f"pillars, seed {seed}: 2 x {pursuer} vs to-corner, {what}",
             f"seed {seed}: 2 x {pursuer} vs to-corner, {what}",
             f"seed {seed}: 2 x {pursuer}, {what}",
             f"2 x {pursuer}, {what}"]
    return next((f for f in forms if len(wrap(f, width - 6)) == 1), forms[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--goals", type=Path, default=Path("runs/team_goals.jsonl"))
    ap.add_argument("--out", type=Path, default=Path("docs/figures"))
    ap.add_argument("--only", choices=["gifs", "heatmaps"], default=None, help="draw only these figures")
    ap.add_argument("--seed", type=int, default=None, help="the GIFs' start (default: picked from --goals)")
    args = ap.parse_args()
    from vistrack.baselines.figures.team_plots import team_heatmap

    if not args.goals.exists() and (args.only != "gifs" or args.seed is None):
        ap.error(f"--goals: {args.goals} does not exist (run scripts/team_goals.py first, or --only gifs --seed N)")
    rows = [json.loads(x) for x in args.goals.read_text().splitlines()] if args.goals.exists() else []
    args.out.mkdir(parents=True, exist_ok=True)
    if args.only != "heatmaps":
        seed = pick_seed(rows) if args.seed is None else args.seed
        for pursuer, name in (("team-field-time", "teams_pair_vs_to-corner.gif"),
                              ("field-time", "teams_independent_vs_to-corner.gif")):
            print(name, ":", gif(seed, pursuer, args.out / name))
    if args.only == "gifs":
        return
    team_heatmap(rows, args.out / "teams_heatmap.png", metric="tracked")
    team_heatmap(rows, args.out / "teams_heatmap_still.png", metric="still")
    print("wrote", args.out / "teams_heatmap.png", args.out / "teams_heatmap_still.png")


if __name__ == "__main__":
    main()
