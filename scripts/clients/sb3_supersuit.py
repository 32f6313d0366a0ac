"""SuperSuit + stable-baselines3: PettingZoo's SB3 tutorial on vistrack, no adapter (docs/clients.md).

The parallel env becomes a vector env with one slot per agent (`pettingzoo_env_to_vec_env_v1`),
copied with `concat_vec_envs_v1`, and one PPO policy plays every agent (parameter sharing).
Pursuer and evader share one observation layout but opposite goals, so `agent_indicator_v0`
appends the role one-hot ([1, 0] pursuer, [0, 1] evader). Evaluation runs the AEC env as the
tutorial does. For one learner against fixed opponents use `vistrack.baselines.sb3.single_agent`.

    python scripts/clients/sb3_supersuit.py --steps 20000
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path


def wrap(env):
    import supersuit as ss

    return ss.agent_indicator_v0(env, type_only=True)


def main(steps: int, games: int) -> None:
    import supersuit as ss
    from stable_baselines3 import PPO

    from vistrack.envs import tracking_v0

    kwargs = {"map": "pillars", "max_cycles": 200}
    env = wrap(tracking_v0.parallel_env(**kwargs))
    env.reset(seed=0)
    vec = ss.pettingzoo_env_to_vec_env_v1(env)
    vec = ss.concat_vec_envs_v1(vec, 4, num_cpus=0, base_class="stable_baselines3")
    model = PPO("MlpPolicy", vec, n_steps=256, batch_size=256, learning_rate=1e-3, device="cpu")
    model.learn(total_timesteps=steps)
    path = Path(tempfile.mkdtemp()) / "ppo_tracking.zip"
    model.save(path)
    vec.close()

    model = PPO.load(path, device="cpu")
    aec = wrap(tracking_v0.env(**kwargs))
    returns = dict.fromkeys(aec.possible_agents, 0.0)
    for game in range(games):
        aec.reset(seed=game)
        for agent in aec.agent_iter():
            obs, reward, termination, truncation, info = aec.last()
            returns[agent] += reward
            action = None if termination or truncation else model.predict(obs, deterministic=True)[0]
            aec.step(action)
    aec.close()
    mean = {a: round(r / games, 2) for a, r in returns.items()}
    print(f"OK sb3+supersuit: {model.num_timesteps} steps learned, mean returns over {games} games {mean}")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20_000, help="PPO timesteps (default: %(default)s)")
    parser.add_argument("--games", type=int, default=5, help="evaluation games (default: %(default)s)")
    args = parser.parse_args()
    main(args.steps, args.games)
