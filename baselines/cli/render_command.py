"""`vistrack render`: play one episode between two registry policies and write it as a GIF or MP4."""

from __future__ import annotations

import argparse
from pathlib import Path

from vistrack.envs.params import GameParams

HELP = "play one episode (pursuer vs evader policy on a map) and write it as an animated GIF or MP4"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--map", default="corner",
                        help="built-in map name or a JSON map file (default: %(default)s)")
    parser.add_argument("--wedge-angle", type=float, default=None,
                        help="obstacle angle of the corner map in rad (default: the corner map's, pi/2)")
    parser.add_argument("--map-seed", type=int, default=None, help="seed of the random map (default: the map's, 0)")
    parser.add_argument("--pursuer", default="greedy", help="pursuer policy name (default: %(default)s)")
    parser.add_argument("--evader", default="random", help="evader policy name (default: %(default)s)")
    parser.add_argument("--seed", type=int, default=0, help="episode seed (default: 0)")
    game = GameParams()
    parser.add_argument("--v-p", type=float, default=game.v_p, help="pursuer speed in m/s (default: %(default)s)")
    parser.add_argument("--v-e", type=float, default=game.v_e, help="evader speed in m/s (default: %(default)s)")
    parser.add_argument("--max-steps", type=int, default=game.max_cycles, help="truncation step (default: %(default)s)")
    parser.add_argument("--stride", type=int, default=2,
                        help="keep every STRIDE-th frame (default: %(default)s)")
    parser.add_argument("--fps", type=int, default=20, help="frames per second of the file (default: 20)")
    parser.add_argument("--out", default="runs/episode.gif",
                        help="output .gif or .mp4 (MP4 needs imageio-ffmpeg; default: %(default)s)")


def run(args: argparse.Namespace) -> int:
    import imageio.v2 as imageio

    from vistrack.envs.infos import WINNER_NAMES
    from vistrack.envs.tracking import TrackingEnv
    from vistrack.policies import registry

    out = Path(args.out)
    if out.suffix.lower() not in (".gif", ".mp4"):
        raise ValueError(f"--out must end in .gif or .mp4, got {args.out!r}")
    if args.stride < 1 or args.fps < 1:
        raise ValueError(f"--stride and --fps must be >= 1, got {args.stride} and {args.fps}")
    if out.suffix.lower() == ".mp4":
        try:
            import imageio_ffmpeg  # noqa: F401
        except ImportError:
            raise ValueError("writing MP4 needs imageio-ffmpeg (pip install imageio-ffmpeg); "
                             "or write a .gif") from None
    given = {"wedge_angle": args.wedge_angle, "map_seed": args.map_seed}
    map_params = {k: v for k, v in given.items() if v is not None}
    env = TrackingEnv(map=args.map, map_params=map_params, v_p=args.v_p, v_e=args.v_e,
                      max_cycles=args.max_steps, render_mode="rgb_array")
    policies = {a: registry.make(args.pursuer if a.startswith("pursuer") else args.evader, a)
                for a in env.possible_agents}
    for p in policies.values():
        p.reset(seed=args.seed)
    obs, _ = env.reset(seed=args.seed)
    frames = [env.render()]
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
    info = next(iter(infos.values()), {})
    print(f"{out}: {len(frames)} frames, {step} steps, {info.get('time', 0.0):.2f} s, "
          f"winner {WINNER_NAMES[info['winner']] if 'winner' in info else '?'}")
    return 0
