"""`vistrack render`: play one episode between two registry policies and write it as a GIF or MP4."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any

import tyro

from vistrack.baselines.options import KeyValues
from vistrack.envs.errors import InputError, check_out_dir
from vistrack.envs.params import GameParams

HELP = "play one episode (pursuer vs evader policy on a map) and write it as an animated GIF or MP4"


@dataclass(frozen=True)
class Args:
    """Play one episode between two registry policies and write it as a GIF or MP4."""

    map: str = "corner"
    """built-in map name or a JSON map file"""
    map_params: KeyValues = field(default_factory=dict)
    """map parameters as KEY=VALUE (e.g. wedge_deg=60, map_seed=3; default: the map's)"""
    pursuer: str = "greedy"
    """pursuer policy name"""
    evader: str = "random"
    """evader policy name"""
    seed: int = 0
    """episode seed"""
    game: Annotated[GameParams, tyro.conf.arg(name="")] = GameParams()
    stride: int = 2
    """keep every STRIDE-th frame"""
    fps: int = 20
    """frames per second of the file"""
    out: str = "runs/episode.gif"
    """output .gif or .mp4 (MP4 needs imageio-ffmpeg)"""


def run(args: Args) -> int:
    import imageio.v2 as imageio

    from vistrack.envs.infos import WINNER_NAMES
    from vistrack.envs.tracking import TrackingEnv
    from vistrack.policies import registry

    out = Path(args.out)
    if out.suffix.lower() not in (".gif", ".mp4"):
        raise InputError(f"--out must end in .gif or .mp4, got {args.out!r}")
    if out.is_dir():
        raise InputError(f"--out {args.out!r} is a folder; give a .gif or .mp4 file")
    check_out_dir(out.parent, f"--out {args.out!r}: folder")
    if args.stride < 1 or args.fps < 1:
        raise InputError(f"--stride and --fps must be >= 1, got {args.stride} and {args.fps}")
    if out.suffix.lower() == ".mp4":
        try:
            import imageio_ffmpeg  # noqa: F401
        except ImportError:
            raise InputError("writing MP4 needs imageio-ffmpeg (pip install imageio-ffmpeg); "
                             "or write a .gif") from None
    env = TrackingEnv(map=args.map, map_params=dict(args.map_params), game=args.game, render_mode="rgb_array")
    policies = {a: registry.make(args.pursuer if a.startswith("pursuer") else args.evader, a)
                for a in env.possible_agents}
    for p in policies.values():
        p.reset(seed=args.seed)
    obs, _ = env.reset(seed=args.seed)
    frames: list[Any] = [env.render()]
    infos: dict = {}
    step = 0
    while env.agents:
        state = env.world_state()
        obs, _, _, _, infos = env.step({a: policies[a].act(obs[a], state) for a in env.agents})
        step += 1
        if step % args.stride == 0 or not env.agents:
            frames.append(env.render())
    env.close()
    out.parent.mkdir(parents=True, exist_ok=True)
    if out.suffix.lower() == ".gif":
        imageio.mimsave(out, frames, duration=1000 / args.fps, loop=0)
    else:
        imageio.mimsave(out, frames, fps=args.fps)
    info: dict[str, Any] = next(iter(infos.values()), {})
    print(f"{out}: {len(frames)} frames, {step} steps, {info.get('time', 0.0):.2f} s, "
          f"winner {WINNER_NAMES[info['winner']] if 'winner' in info else '?'}")
    return 0
