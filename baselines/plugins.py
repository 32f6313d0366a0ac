"""What vistrack.baselines adds to the layers below it, registered from here (``import
vistrack.baselines`` calls `register`; idempotent, imports nothing heavy):

* Gymnasium ids "vistrack/Evader-v0" (the learner is the evader; ``pursuer=`` names the fixed
  opponent policy) and "vistrack/Pursuer-v0" (``evader=``), entry points as strings into
  `vistrack.baselines.sb3.single_agent`. Gymnasium 1.x has no plug-in discovery, so without a
  prior import use the module prefix:
  ``gymnasium.make("vistrack.baselines:vistrack/Evader-v0", pursuer="greedy", map="pillars")``.
* The shipped learned models by name (`vistrack.baselines.sb3.shipped`) and the loader of
  saved SB3 models (``*.zip`` with a ``.json`` sidecar) in `vistrack.policies.registry`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

GYM_IDS = {"vistrack/Evader-v0": "vistrack.baselines.sb3.single_agent:EvaderEnv",
           "vistrack/Pursuer-v0": "vistrack.baselines.sb3.single_agent:PursuerEnv"}


def register_gymnasium_envs() -> None:
    """Register "vistrack/Evader-v0" and "vistrack/Pursuer-v0" with Gymnasium."""
    import gymnasium

    for env_id, entry_point in GYM_IDS.items():
        if env_id not in gymnasium.registry:
            # the env truncates itself at max_cycles: no TimeLimit wrapper
            gymnasium.register(env_id, entry_point=entry_point, max_episode_steps=None)


def _load_sb3(path: str | Path, agent: str, **kwargs: Any) -> Any:
    from vistrack.baselines.sb3.adapters import load_policy  # torch and SB3 load here, on use

    return load_policy(path, agent, **kwargs)


def _register_shipped() -> None:
    from vistrack.baselines.sb3.shipped import register_shipped

    register_shipped()


def register() -> None:
    """Register the Gymnasium ids, the shipped models and the ``*.zip`` loader."""
    from vistrack.policies import registry

    register_gymnasium_envs()
    registry.add_provider(_register_shipped)
    registry.register_loader(".zip", _load_sb3)
