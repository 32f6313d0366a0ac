"""RLlib: PPO on vistrack through RLlib's `ParallelPettingZooEnv`, no adapter (docs/clients.md).

As in RLlib's PettingZoo examples: register an env creator, map agents to modules (here one
module per role, "pursuer" and "evader", so several pursuers share one) and call `train()`.
RLlib's wrapper calls ``env.render(mode)``, which the env accepts.

    python scripts/clients/rllib_ppo.py --iterations 1
"""

from __future__ import annotations

import argparse


def env_creator(config: dict):
    from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv

    from vistrack.envs import tracking_v0

    return ParallelPettingZooEnv(tracking_v0.parallel_env(**config))


def main(iterations: int, n_pursuers: int) -> None:
    import ray
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.core.rl_module.multi_rl_module import MultiRLModuleSpec
    from ray.rllib.core.rl_module.rl_module import RLModuleSpec
    from ray.tune.registry import register_env

    env = env_creator({"map": "pillars", "render_mode": "rgb_array"})
    env.reset(seed=0)
    frame = env.render()  # the wrapper calls par_env.render(mode)
    env.close()
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    register_env("vistrack", env_creator)
    roles = {"pursuer", "evader"}
    config = (
        PPOConfig()
        .environment("vistrack", env_config={"map": "pillars", "max_cycles": 200, "n_pursuers": n_pursuers})
        .multi_agent(policies=roles, policy_mapping_fn=lambda agent_id, *args, **kwargs: agent_id.split("_")[0])
        .rl_module(rl_module_spec=MultiRLModuleSpec(rl_module_specs={r: RLModuleSpec() for r in roles}))
        .env_runners(num_env_runners=0)
        .training(train_batch_size_per_learner=800, minibatch_size=200, num_epochs=2)
    )
    algo = config.build_algo()
    for i in range(iterations):
        result = algo.train()
        returns = result["env_runners"].get("module_episode_returns_mean", {})
        print(f"iteration {i + 1}: {result['env_runners'].get('num_episodes', 0)} episodes, "
              f"mean returns per module {returns}")
    algo.stop()
    ray.shutdown()
    print(f"OK rllib: {iterations} PPO train() call(s), modules {sorted(roles)}, render() frame {frame.shape}")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=1, help="train() calls (default: %(default)s)")
    parser.add_argument("--pursuers", type=int, default=2, help="number of pursuers (default: %(default)s)")
    args = parser.parse_args()
    main(args.iterations, args.pursuers)
