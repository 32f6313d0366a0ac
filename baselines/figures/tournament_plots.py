"""Tournament figures: a pursuer x evader heatmap per map and GIFs of interesting episodes.

Heatmap cells show the mean tracking time (s; colour from 0 to the horizon) and the
escape rate; matchups not played on a map (a policy restricted to other maps) are grey.

"Interesting" matchups of a map, in order: the champions' matchup (the best pursuer by
worst case against the best evader by best case), then the most contested ones (escape
rate closest to 1/2, ties by the wider confidence interval). Each GIF replays, with the env's "rgb_array" rendering, the
episode of the matchup whose tracking time is the median of its episodes, from the
stored start positions: episodes are deterministic given (matchup, map, seed), so the
replay is the recorded episode. Frames are subsampled to at most `max_frames` and
downscaled until the file is under `max_bytes`.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from vistrack.baselines.tournament.leaderboard import MatchupStats, rank_evaders, rank_pursuers, short


def heatmap(stats: Sequence[MatchupStats], map_label: str, path: str | os.PathLike[str], *,
            pursuers: Sequence[str], evaders: Sequence[str], horizon: float) -> None:
    """Write the pursuer x evader heatmap PNG of one map."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    by_key = {(s.pursuer, s.evader): s for s in stats if s.map == map_label}
    ps = [p for p in pursuers if any(k[0] == p for k in by_key)]
    es = [e for e in evaders if any(k[1] == e for k in by_key)]
    grid = np.full((len(ps), len(es)), np.nan)
    for i, p in enumerate(ps):
        for j, e in enumerate(es):
            if (s := by_key.get((p, e))) is not None:
                grid[i, j] = s.mean
    fig, ax = plt.subplots(figsize=(1.6 + 1.25 * len(es), 1.2 + 0.55 * len(ps)), dpi=100)
    cmap = matplotlib.colormaps["viridis"].with_extremes(bad="#d0d0d0")
    im = ax.imshow(np.ma.masked_invalid(grid), cmap=cmap, vmin=0.0, vmax=horizon, aspect="auto")
    for i, p in enumerate(ps):
        for j, e in enumerate(es):
            s = by_key.get((p, e))
            if s is None:
                ax.text(j, i, "—", ha="center", va="center", fontsize=8, color="#555555")
                continue
            dark = s.mean < 0.6 * horizon
            ax.text(j, i, f"{s.mean:.1f}\n{s.escape_rate:.0%} esc", ha="center", va="center",
                    fontsize=7.5, color="white" if dark else "black")
    ax.set_xticks(range(len(es)), [short(e) for e in es], rotation=30, ha="right", fontsize=8)
    ax.set_yticks(range(len(ps)), [short(p) for p in ps], fontsize=8)
    ax.set_xlabel("evader")
    ax.set_ylabel("pursuer")
    n = sorted({s.n for s in by_key.values()})
    ax.set_title(f"map {map_label}: mean tracking time ({'/'.join(map(str, n))} episodes)", fontsize=9)
    fig.colorbar(im, ax=ax, label="tracking time (s)", fraction=0.05, pad=0.02)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def interesting(stats: Sequence[MatchupStats], map_label: str, k: int) -> list[MatchupStats]:
    """The `k` most interesting matchups of a map (see the module docstring)."""
    ms = [s for s in stats if s.map == map_label]
    if not ms or k <= 0:
        return []
    p_best = rank_pursuers(stats, map_label)[0].pursuer
    e_best = rank_evaders(stats, map_label)[0].evader
    chosen = [s for s in ms if (s.pursuer, s.evader) == (p_best, e_best)] or [ms[0]]

    def contested(s: MatchupStats) -> tuple[float, float, str, str]:
        hw = 0.0 if math.isnan(s.half_width) else s.half_width
        return (abs(s.escape_rate - 0.5), -hw, s.pursuer, s.evader)

    for s in sorted(ms, key=contested):
        if len(chosen) >= k:
            break
        if (s.pursuer, s.evader) != (chosen[0].pursuer, chosen[0].evader):
            chosen.append(s)
    return chosen


def median_row(rows: Sequence[Mapping[str, Any]], s: MatchupStats) -> Mapping[str, Any]:
    """The episode row of a matchup whose tracking time is the (lower) median; ties by seed."""
    rs = sorted((r for r in rows if (r["map"], r["pursuer"], r["evader"]) == (s.map, s.pursuer, s.evader)),
                key=lambda r: (float(r["tracking_time"]), int(r["seed"])))
    if not rs:
        raise ValueError(f"no rows for {s.pursuer} vs {s.evader} on {s.map!r}")
    return rs[(len(rs) - 1) // 2]


def render_episode(row: Mapping[str, Any], env_kwargs: Mapping[str, Any], *,
                   lineup: Mapping[str, str] | None = None, max_frames: int = 80) -> list[np.ndarray]:
    """Replay one stored episode with "rgb_array" rendering; at most `max_frames` frames (+ the last).

    Args:
        row: the episode's row (policies, seed, start positions, steps).
        env_kwargs: the map's TrackingEnv kwargs.
        lineup: agent id -> what to build each policy from (default: the row's policy names).
        max_frames: frames kept (every k-th step).
    """
    from vistrack.envs.tracking import TrackingEnv
    from vistrack.policies.play import build_lineup

    env = TrackingEnv(render_mode="rgb_array", **dict(env_kwargs))
    try:
        lineup = lineup or {"pursuer_0": row["pursuer"], "evader_0": row["evader"]}
        policies = build_lineup(dict(lineup), env.possible_agents)
        seed = int(row["seed"])
        for p in policies.values():
            p.reset(seed=seed)
        obs, _ = env.reset(seed=seed, options={a: tuple(v) for a, v in row["start"].items()})
        every = max(1, math.ceil((int(row["steps"]) + 1) / max_frames))
        frames, step = [env.render()], 0
        while env.agents:
            state = env.world_state()
            obs, _, term, trunc, _ = env.step({a: policies[a].act(obs[a], state) for a in env.agents})
            step += 1
            done = any(term.values()) or any(trunc.values())
            if step % every == 0 or done:
                frames.append(env.render())
            if done:
                break
        return [np.asarray(f, dtype=np.uint8) for f in frames]
    finally:
        env.close()


def write_gif(frames: Sequence[np.ndarray], path: str | os.PathLike[str], *, caption: str = "",
              fps: float = 12.0, max_bytes: int = 1_000_000, width: int = 400) -> int:
    """Write frames as a looping GIF under `max_bytes` (downscaling as needed); returns its size.

    Args:
        frames: (H, W, 3) uint8 images.
        path: output file.
        caption: a line of text drawn on a strip above every frame.
        fps: playback frames per second.
        max_bytes: size limit; the frames are downscaled by 3/4 until the file fits.
        width: initial width in pixels (frames are never upscaled).
    """
    from PIL import Image, ImageDraw

    path = Path(path)
    if not frames:
        raise ValueError("write_gif needs at least one frame")
    while True:
        imgs = []
        for f in frames:
            im = Image.fromarray(f)
            if im.width > width:
                im = im.resize((width, max(1, round(im.height * width / im.width))), Image.Resampling.LANCZOS)
            if caption:
                framed = Image.new("RGB", (im.width, im.height + 14), "white")
                framed.paste(im, (0, 14))
                ImageDraw.Draw(framed).text((3, 1), caption, fill="black")
                im = framed
            imgs.append(im.quantize(colors=64, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE))
        imgs[0].save(path, save_all=True, append_images=imgs[1:], duration=round(1000 / fps), loop=0,
                     optimize=True, disposal=1)
        size = path.stat().st_size
        if size <= max_bytes or width <= 80:
            return size
        width = int(width * 0.75)
