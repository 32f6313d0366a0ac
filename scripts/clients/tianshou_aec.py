"""Tianshou 2.x: the AEC env in Tianshou's `PettingZooEnv`, one PPO learner per agent (docs/clients.md).

As in Tianshou's PettingZoo examples: wrap the AEC env, vectorise it with `DummyVectorEnv`, give
every agent its own algorithm inside `MultiAgentOnPolicyAlgorithm` and train with the on-policy
trainer; then collect a few test episodes. No adapter: Tianshou needs identical observation and
action spaces for all agents, which the env has (one layout for every role).

    python scripts/clients/tianshou_aec.py --epochs 2 --steps-per-epoch 2000
"""

from __future__ import annotations

import argparse


def make_env():
    from tianshou.env import PettingZooEnv

    from vistrack.envs import tracking_v0

    return PettingZooEnv(tracking_v0.env(map="pillars", max_cycles=200))


def ppo_agent(env):
    import torch
    from tianshou.algorithm import PPO
    from tianshou.algorithm.modelfree.reinforce import ProbabilisticActorPolicy
    from tianshou.algorithm.optim import AdamOptimizerFactory
    from tianshou.utils.net.common import Net
    from tianshou.utils.net.continuous import ContinuousActorProbabilistic, ContinuousCritic

    obs_dim, act_dim = env.observation_space.shape[0], env.action_space.shape[0]
    actor = ContinuousActorProbabilistic(preprocess_net=Net(state_shape=obs_dim, hidden_sizes=[64, 64]),
                                         action_shape=act_dim, unbounded=True)
    critic = ContinuousCritic(preprocess_net=Net(state_shape=obs_dim, hidden_sizes=[64, 64]))

    def dist(loc_scale):
        loc, scale = loc_scale
        return torch.distributions.Independent(torch.distributions.Normal(loc, scale), 1)

    policy = ProbabilisticActorPolicy(actor=actor, dist_fn=dist, action_space=env.action_space,
                                      action_scaling=False, action_bound_method="clip")  # already [-1, 1]
    return PPO(policy=policy, critic=critic, optim=AdamOptimizerFactory(lr=3e-4))


def main(epochs: int, steps_per_epoch: int) -> None:
    import numpy as np
    import torch
    from tianshou.algorithm.multiagent.marl import MultiAgentOnPolicyAlgorithm
    from tianshou.data import Collector, VectorReplayBuffer
    from tianshou.env import DummyVectorEnv
    from tianshou.trainer import OnPolicyTrainerParams

    torch.manual_seed(0)
    env = make_env()
    algorithm = MultiAgentOnPolicyAlgorithm(algorithms=[ppo_agent(env) for _ in env.agents], env=env)
    train_envs = DummyVectorEnv([make_env for _ in range(4)])
    test_envs = DummyVectorEnv([make_env for _ in range(2)])
    train_envs.seed(0)
    test_envs.seed(100)
    train = Collector(algorithm.policy, train_envs, VectorReplayBuffer(4000, len(train_envs)))
    test = Collector(algorithm.policy, test_envs)
    result = algorithm.run_training(OnPolicyTrainerParams(
        training_collector=train, test_collector=test, max_epochs=epochs, epoch_num_steps=steps_per_epoch,
        collection_step_num_env_steps=800, batch_size=256, update_step_num_repetitions=2,
        test_step_num_episodes=2, show_progress=False, verbose=False,
        multi_agent_return_reduction=lambda returns: returns[:, 0]))  # score: pursuer_0's return
    stats = test.collect(n_episode=2, reset_before_collect=True)
    returns = np.asarray(stats.returns)  # (episodes, agents): agents in env.agents order
    print(f"OK tianshou: {result.timing.total_time:.1f} s of training, {int(stats.n_collected_episodes)} "
          f"test episodes, mean returns {dict(zip(env.agents, returns.mean(axis=0).round(2).tolist(), strict=True))}")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--epochs", type=int, default=2, help="trainer epochs (default: %(default)s)")
    parser.add_argument("--steps-per-epoch", type=int, default=2000, help="env steps per epoch (default: %(default)s)")
    args = parser.parse_args()
    main(args.epochs, args.steps_per_epoch)
