"""TorchRL: vistrack through TorchRL's own `PettingZooWrapper`, no adapter (docs/clients.md).

TorchRL's `PettingZooEnv(task=...)` only knows PettingZoo's bundled tasks, so wrap the env
object. Agents are grouped by name prefix ("pursuer": n agents, "evader": 1); each group gets a
`MultiAgentMLP` policy (parameter sharing inside the group) and a collector gathers frames
across episode ends (the wrapper resets by itself).

    python scripts/clients/torchrl_collect.py --frames 2000
"""

from __future__ import annotations

import argparse


def main(frames: int, n_pursuers: int) -> None:
    import torch
    from tensordict.nn import TensorDictModule, TensorDictSequential
    from torchrl.collectors import Collector
    from torchrl.envs import PettingZooWrapper, RewardSum, TransformedEnv
    from torchrl.envs.utils import check_env_specs
    from torchrl.modules import MultiAgentMLP, TanhModule

    from vistrack.envs import tracking_v0

    env = PettingZooWrapper(env=tracking_v0.parallel_env(map="pillars", n_pursuers=n_pursuers,
                                                         max_cycles=200), seed=0)
    # one return per group, reset with the whole env (TorchRL's multi-agent tutorials do the same)
    env = TransformedEnv(env, RewardSum(in_keys=env.reward_keys, reset_keys=["_reset"] * len(env.group_map)))
    check_env_specs(env)
    modules = []
    for group, agents in env.group_map.items():  # {"pursuer": [...], "evader": ["evader_0"]}
        obs_dim = env.observation_spec[group, "observation"].shape[-1]
        net = MultiAgentMLP(obs_dim, 2, n_agents=len(agents), centralized=False, share_params=True,
                            depth=2, num_cells=64)
        modules += [TensorDictModule(net, in_keys=[(group, "observation")], out_keys=[(group, "param")]),
                    TanhModule(in_keys=[(group, "param")], out_keys=[(group, "action")],
                               spec=env.full_action_spec[group, "action"])]
    policy = TensorDictSequential(*modules)
    collector = Collector(env, policy, frames_per_batch=frames // 2, total_frames=frames)
    done_episodes = 0
    for batch in collector:
        done = batch["next", "done"].squeeze(-1)
        done_episodes += int(done.sum())
        returns = batch["next", "pursuer", "episode_reward"][done].mean() if done.any() else torch.nan
        winners = batch["next", "evader", "info", "winner"][done].flatten().tolist()
        print(f"batch of {batch.numel()} frames: {int(done.sum())} episodes ended, "
              f"mean pursuer return {float(returns):.2f} s, winner codes {winners}")
    collector.shutdown()
    print(f"OK torchrl: {frames} frames, {done_episodes} episodes")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=2000, help="frames to collect (default: %(default)s)")
    parser.add_argument("--pursuers", type=int, default=2, help="number of pursuers (default: %(default)s)")
    args = parser.parse_args()
    main(args.frames, args.pursuers)
