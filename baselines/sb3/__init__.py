"""vistrack.baselines.sb3: learned policies with stable-baselines3 (torch imported lazily).

Modules: `single_agent` (Gymnasium single-agent views, registered as "vistrack/Evader-v0" and
"vistrack/Pursuer-v0" by `vistrack.baselines.plugins`), `wrappers` (action repeat, gain, shaping, finite-T*
starts), `features` (observation scaling in front of the MLP), `adapters` (`SB3Policy`, model
loading, sidecars), `callbacks` (evaluation, checkpoints, progress), `train` (`vistrack train`),
`shipped` (the models in ``models/``, registered by name).
"""
