"""PettingZoo entry points of the tracking env, version 0 (see `vistrack.envs.tracking`).

    from vistrack.envs import tracking_v0
    env = tracking_v0.parallel_env(map="pillars", render_mode="rgb_array")   # ParallelEnv
    aec = tracking_v0.env(map="corner")                                      # AEC, via PettingZoo
"""

from __future__ import annotations

from typing import Any

from pettingzoo.utils import parallel_to_aec
from pettingzoo.utils.env import AECEnv

from vistrack.envs.tracking import TrackingEnv

raw_env = TrackingEnv
"""The unwrapped ParallelEnv class (PettingZoo's naming)."""


def parallel_env(**kwargs: Any) -> TrackingEnv:
    """A `TrackingEnv(**kwargs)`; kwargs are `EnvConfig` fields plus `render_mode`."""
    return TrackingEnv(**kwargs)


def env(**kwargs: Any) -> AECEnv:
    """The AEC version (PettingZoo's parallel -> AEC conversion, order checks included)."""
    return parallel_to_aec(TrackingEnv(**kwargs))
