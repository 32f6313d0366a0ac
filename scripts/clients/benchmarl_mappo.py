"""BenchMARL: a tiny MAPPO experiment on a custom task that wraps vistrack (docs/clients.md).

BenchMARL finds tasks by enum, and its PettingZoo tasks build envs by PettingZoo task name,
which knows only PettingZoo's bundled envs. So a third-party env is a `TaskClass` whose
`get_env_fun` wraps the env object in TorchRL's `PettingZooWrapper`; every spec method is
inherited from BenchMARL's own PettingZoo class. The two groups ("pursuer", "evader") get their
own policies; the critic sees the global `state()`.

    python scripts/clients/benchmarl_mappo.py --frames 6000
"""

from __future__ import annotations

import argparse
import sys
import tempfile

from benchmarl.environments.common import Task
from benchmarl.environments.pettingzoo.common import PettingZooClass


class VistrackClass(PettingZooClass):
    """The tracking env as a BenchMARL task; `config` holds `tracking_v0.parallel_env` kwargs."""

    def get_env_fun(self, num_envs, continuous_actions, seed, device):
        from torchrl.envs import PettingZooWrapper

        from vistrack.envs import tracking_v0

        config = dict(self.config)
        return lambda: PettingZooWrapper(env=tracking_v0.parallel_env(**config), seed=seed, device=device,
                                         return_state=True, categorical_actions=True)

    def supports_continuous_actions(self) -> bool:
        return True

    def supports_discrete_actions(self) -> bool:
        return False

    def has_state(self) -> bool:
        return True

    def has_render(self, env) -> bool:
        return False

    def max_steps(self, env) -> int:
        return int(self.config.get("max_cycles", 600))

    @staticmethod
    def env_name() -> str:
        return "vistrack"


class VistrackTask(Task):
    """BenchMARL's handle on the task: ``VistrackTask.TRACKING.get_task(config={...})``."""

    TRACKING = None

    @staticmethod
    def associated_class():
        return VistrackClass


def main(frames: int) -> None:
    from benchmarl.algorithms import MappoConfig
    from benchmarl.experiment import Experiment, ExperimentConfig
    from benchmarl.models.mlp import MlpConfig

    task = VistrackTask.TRACKING.get_task(config={"map": "pillars", "max_cycles": 100})
    config = ExperimentConfig.get_from_yaml()
    config.max_n_frames = frames
    config.on_policy_collected_frames_per_batch = frames // 3
    config.on_policy_n_envs_per_worker = 2
    config.on_policy_n_minibatch_iters = 2
    config.on_policy_minibatch_size = 200
    config.evaluation = True
    config.evaluation_interval = frames // 3
    config.evaluation_episodes = 2
    config.loggers = ["csv"]
    config.create_json = True
    config.checkpoint_interval = 0
    config.render = False
    config.save_folder = tempfile.mkdtemp()
    config.train_device = config.sampling_device = "cpu"
    experiment = Experiment(task=task, algorithm_config=MappoConfig.get_from_yaml(),
                            model_config=MlpConfig.get_from_yaml(), critic_model_config=MlpConfig.get_from_yaml(),
                            seed=0, config=config)
    experiment.run()
    print(f"OK benchmarl: MAPPO on {VistrackTask.TRACKING.name}, {experiment.total_frames} frames, "
          f"groups {list(experiment.group_map)}")
    print(f"outputs (CSV logs, JSON results) in {experiment.folder_name}", file=sys.stderr)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=6000, help="frames to train on (default: %(default)s)")
    main(parser.parse_args().frames)
