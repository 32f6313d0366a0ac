"""Registry entries: PettingZoo "vistrack/tracking-v0" and Gymnasium's single-agent views.

* PettingZoo (>= 1.27): ``pettingzoo.make("parallel", "vistrack/tracking-v0", map="corner")``
  and ``pettingzoo.make("aec", ...)`` once ``vistrack.envs`` is imported (PettingZoo has no
  plug-in discovery). PettingZoo 1.26 (what AgileRL 2.58 installs) has no registry (no
  ``pettingzoo.register`` or ``make``): there nothing is registered and the env is built from
  its class or ``tracking_v0.parallel_env(...)`` / ``tracking_v0.env(...)``, as with any
  PettingZoo env of that release.
* Gymnasium: "vistrack/Evader-v0" (the learner is the evader; ``pursuer=`` names the fixed
  opponent policy) and "vistrack/Pursuer-v0" (``evader=``), with entry points as strings into
  `vistrack.baselines.single_agent`, so registering imports nothing heavy. Gymnasium 1.x has no
  plug-in discovery either (the ``gymnasium.envs`` entry point in pyproject.toml only served
  0.26-0.29), so without a prior import use its module prefix:
  ``gymnasium.make("vistrack.envs:vistrack/Evader-v0", pursuer="greedy", map="pillars")``.

Both functions are idempotent; ``import vistrack.envs`` calls them.
"""

from __future__ import annotations

PETTINGZOO_ID = "vistrack/tracking-v0"
GYM_IDS = {"vistrack/Evader-v0": "vistrack.baselines.single_agent:EvaderEnv",
           "vistrack/Pursuer-v0": "vistrack.baselines.single_agent:PursuerEnv"}


def register_pettingzoo_envs() -> bool:
    """Register the parallel and AEC versions of the tracking env with PettingZoo.

    Returns:
        Whether this PettingZoo has a registry (False on 1.26 and older: nothing to do).
    """
    import pettingzoo

    if getattr(pettingzoo, "register", None) is None:
        return False
    if PETTINGZOO_ID not in pettingzoo.parallel_registry:
        pettingzoo.register("parallel", PETTINGZOO_ID, entry_point="vistrack.envs.tracking_v0:parallel_env")
    if PETTINGZOO_ID not in pettingzoo.aec_registry:
        pettingzoo.register("aec", PETTINGZOO_ID, entry_point="vistrack.envs.tracking_v0:env")
    return True


def register_gymnasium_envs() -> None:
    """Register "vistrack/Evader-v0" and "vistrack/Pursuer-v0" with Gymnasium."""
    import gymnasium

    for env_id, entry_point in GYM_IDS.items():
        if env_id not in gymnasium.registry:
            # the env truncates itself at max_cycles: no TimeLimit wrapper
            gymnasium.register(env_id, entry_point=entry_point, max_episode_steps=None)
