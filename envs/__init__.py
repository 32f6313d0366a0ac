"""vistrack.envs: the pursuit-evasion simulation (pymunk world, line of sight, PettingZoo env).

Importing it registers "vistrack/tracking-v0" with PettingZoo and "vistrack/Evader-v0",
"vistrack/Pursuer-v0" with Gymnasium (see `vistrack.envs.registration`). Modules:
`config` (EnvConfig), `maps` (JSON maps, built-ins, load_map), `world` (pymunk motion),
`visibility` (exact line of sight), `render` (pygame), `tracking` (TrackingEnv, its doc page),
`tracking_v0` (PettingZoo entry points), `state` (TrackingMap, WorldState).
"""

from vistrack.envs.registration import register_gymnasium_envs, register_pettingzoo_envs

register_pettingzoo_envs()
register_gymnasium_envs()
