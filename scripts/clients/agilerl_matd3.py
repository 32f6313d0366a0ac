"""AgileRL: its PettingZoo MATD3 tutorial loop on vistrack, no adapter (docs/clients.md).

AgileRL's multi-agent algorithms take the parallel env through its own async vector env
(`make_multi_agent_vect_envs`). The loop is the tutorial's: a small population, actions from
each agent, transitions into a replay buffer, learning every `learn_step`, evaluation, then
tournament selection and mutation. AgileRL 2.58 pins pettingzoo < 1.27 (1.26.1 has no env
registry: vistrack then registers nothing and is built from `tracking_v0`).

    python scripts/clients/agilerl_matd3.py --steps 4000
"""

from __future__ import annotations

import argparse


def make_env():
    from vistrack.envs import tracking_v0

    return tracking_v0.parallel_env(map="pillars", max_cycles=200)


def train(agent, env, memory, steps: int, num_envs: int) -> list[float]:
    """One training stretch of `agent` (the tutorial's inner loop); returns finished episodes' scores."""
    import numpy as np
    from agilerl.components.data import MultiAgentTransition

    obs, info = env.reset()
    scores, done_scores = np.zeros(num_envs), []
    for idx_step in range(steps // num_envs):
        action, raw_action = agent.get_action(obs=obs, infos=info)
        next_obs, reward, termination, truncation, info = env.step(action)
        scores += np.sum(np.array(list(reward.values())).transpose(), axis=-1)
        transition = MultiAgentTransition(obs=obs, action=raw_action, reward=reward, next_obs=next_obs,
                                          done=termination).to_tensordict()
        transition.batch_size = [num_envs]
        memory.add(transition)
        if idx_step % max(1, agent.learn_step // num_envs) == 0 and len(memory) >= agent.batch_size:
            agent.learn(memory.sample(agent.batch_size))
        obs = next_obs
        ended = [i for i, (d, t) in enumerate(zip(np.array(list(termination.values())).T,
                                                   np.array(list(truncation.values())).T, strict=True))
                 if np.any(d) or np.any(t)]
        for i in ended:
            done_scores.append(float(scores[i]))
            scores[i] = 0.0
        agent.reset_action_noise(ended)
    return done_scores


def main(steps: int, num_envs: int) -> None:
    import numpy as np
    import torch
    from agilerl.algorithms import MATD3
    from agilerl.components.replay_buffer import ReplayBuffer
    from agilerl.hpo.mutation import Mutations
    from agilerl.hpo.tournament import TournamentSelection
    from agilerl.utils.utils import make_multi_agent_vect_envs, run_selection_and_mutation

    torch.manual_seed(0)
    env = make_multi_agent_vect_envs(env=make_env, num_envs=num_envs)
    pop = MATD3.population(
        size=2, observation_space=[env.single_observation_space(a) for a in env.agents],
        action_space=[env.single_action_space(a) for a in env.agents], agent_ids=env.agents,
        net_config={"latent_dim": 64, "encoder_config": {"hidden_size": [64]}, "head_config": {"hidden_size": [64]}},
        batch_size=128, learn_step=100, vect_noise_dim=num_envs, device="cpu")
    memory = ReplayBuffer(max_size=100_000, device="cpu")
    tournament = TournamentSelection(tournament_size=2, elitism=True, population_size=len(pop))
    mutations = Mutations(no_mutation=0.2, architecture=0.2, new_layer_prob=0.2, parameters=0.2, activation=0,
                          rl_hp=0.2, mutation_sd=0.1, rand_seed=1, device="cpu")
    episodes = 0
    for agent in pop:
        agent.set_training_mode(True)
        agent.init_training_step()
        episode_scores = train(agent, env, memory, steps, num_envs)
        episodes += len(episode_scores)
        agent.add_scores(episode_scores)
        agent.finalize_training_step(steps)
    # per-agent test scores: the game is zero-sum, so the tutorial's summed score is always 0
    fitness = [np.asarray(agent.test(env, max_steps=None, loop=1, sum_scores=False)).round(2).tolist()
               for agent in pop]
    pop = run_selection_and_mutation(tournament, population=pop, mutation=mutations, env_name="vistrack/tracking-v0",
                                     algo="MATD3", save_elite=False)
    env.close()
    print(f"OK agilerl: {len(pop)} MATD3 agents x {steps} steps, {episodes} training episodes, "
          f"test scores [{', '.join(env.agents)}] per agent {fitness}")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=4000, help="env steps per agent (default: %(default)s)")
    parser.add_argument("--envs", type=int, default=2, help="vectorised envs (default: %(default)s)")
    args = parser.parse_args()
    main(args.steps, args.envs)
