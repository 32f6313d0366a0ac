"""vistrack.envs: the pursuit-evasion simulation (pymunk world, line of sight, PettingZoo env).

    import pettingzoo, vistrack.envs
    env = pettingzoo.make("parallel", "vistrack/tracking-v0", map="pillars")   # or TrackingEnv(...)

Public API: `TrackingEnv` (its module docstring is the env's doc page), `EnvConfig`,
`GameParams`, `parallel_env` / `env` / `raw_env` (PettingZoo's creation functions), maps
(`load_map`, `TrackingMap`) and the privileged policies' snapshot `WorldState`. Importing it
registers "vistrack/tracking-v0" with PettingZoo (`registration`); nothing here knows of the
layers above (policies, baselines).

Modules: `params` (GameParams), `config` (EnvConfig), `maps/` (JSON maps, built-ins,
validation, `load_map`), `world` (pymunk motion), `visibility` (exact line of sight),
`observation` (observations and state), `polygons` (orientation, convexity, convex pieces),
`render` (pygame, lazy), `tracking` (TrackingEnv), `tracking_v0` (PettingZoo entry points),
`state` (TrackingMap, WorldState), `contact` (exact disc contact), and the sub-package `batch`:
`BatchTrackingEnv` (B worlds at once), importable from here (lazily: numba loads only when it
is used).
"""

from typing import Any

from vistrack.envs.config import ConfigError, EnvConfig
from vistrack.envs.maps import load_map
from vistrack.envs.params import GameParams
from vistrack.envs.registration import register_pettingzoo_envs
from vistrack.envs.state import TrackingMap, WorldState
from vistrack.envs.tracking import TrackingEnv
from vistrack.envs.tracking_v0 import env, parallel_env, raw_env

__all__ = ["BatchTrackingEnv", "BatchWorldState", "ConfigError", "EnvConfig", "GameParams", "TrackingEnv",
           "TrackingMap", "WorldState", "env", "load_map", "parallel_env", "raw_env"]

register_pettingzoo_envs()

_BATCH = ("BatchTrackingEnv", "BatchWorldState")


def __getattr__(name: str) -> Any:
    if name in _BATCH:
        from vistrack.envs import batch

        return getattr(batch, name)
    raise AttributeError(f"module 'vistrack.envs' has no attribute {name!r}")
