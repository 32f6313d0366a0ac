"""PettingZoo registry entries of the tracking env: "vistrack/tracking-v0", parallel and AEC.

``pettingzoo.make("parallel", "vistrack/tracking-v0", map="corner")`` and
``pettingzoo.make("aec", ...)`` once ``vistrack.envs`` is imported (PettingZoo has no plug-in
discovery). PettingZoo 1.26 (what AgileRL 2.58 installs) has no registry (no
``pettingzoo.register`` or ``make``): there nothing is registered and the env is built from its
class or ``tracking_v0.parallel_env(...)`` / ``tracking_v0.env(...)``, as with any PettingZoo env
of that release. The Gymnasium single-agent views live in `vistrack.baselines` and are
registered from there. Idempotent; ``import vistrack.envs`` calls it.
"""

from __future__ import annotations

PETTINGZOO_ID = "vistrack/tracking-v0"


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
