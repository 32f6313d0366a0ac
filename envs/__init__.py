"""vistrack.envs: the pursuit-evasion simulation (pymunk world, line of sight, PettingZoo env).

Importing it registers "vistrack/tracking-v0" with PettingZoo and "vistrack/Evader-v0",
"vistrack/Pursuer-v0" with Gymnasium (see `vistrack.envs.registration`). Modules:
`config` (EnvConfig), `maps` (JSON maps, built-ins, load_map), `world` (pymunk motion),
`visibility` (exact line of sight), `render` (pygame), `tracking` (TrackingEnv, its doc page),
`tracking_v0` (PettingZoo entry points), `state` (TrackingMap, WorldState), `contact` (exact
disc contact), and the sub-package `batch`: `BatchTrackingEnv` (B worlds at once), importable
from here (lazily: numba loads only when it is used).
"""

from typing import Any

from vistrack.envs.registration import register_gymnasium_envs, register_pettingzoo_envs

register_pettingzoo_envs()
register_gymnasium_envs()


_BATCH = ("BatchTrackingEnv", "BatchWorldState")


def __getattr__(name: str) -> Any:
    if name in _BATCH:
        from vistrack.envs import batch

        return getattr(batch, name)
    raise AttributeError(f"module 'vistrack.envs' has no attribute {name!r}")
