"""vistrack.policies: the Policy protocol, the corner solver, pursuit fields, scripted policies, play().

    from vistrack.policies import make, play
    (result,) = play({"pursuer_0": "field-time", "evader_0": "to-corner"}, [0], env_kwargs={"map": "pillars"})

Public API: `Policy` (the protocol), `make` (a policy by registry name or model path),
`make_batch` (the batched form of a policy, for B worlds at once),
`names` (the registered names of a role), `play` (seeded episodes of a line-up),
`EpisodeResult`. Modules: `base` (protocol, registry entries), `registry`, `builtin` (the
built-in entries), `play`, `starts` (shared starts, the one T* helper), `scripted`,
`pursuers`, `evaders`, `map_corners` (map corners, shared-corner geometry), `fields` (pursuit fields, paper §IV),
`corner_pursuer` (the receding-horizon corner pursuer), `corner/` (the corner game, §III),
`batch/` (`make_batch`: the same policies for B worlds of `vistrack.envs.BatchTrackingEnv`,
re-exported here lazily, so that numba loads only when it is used).
Learned policies are registered by `vistrack.baselines`; nothing here imports it.
"""

from typing import Any

from vistrack.policies.base import Policy
from vistrack.policies.play import EpisodeResult, play
from vistrack.policies.registry import make, names

__all__ = ["EpisodeResult", "Policy", "make", "make_batch", "names", "play"]


def __getattr__(name: str) -> Any:
    if name == "make_batch":
        from vistrack.policies.batch import make_batch

        return make_batch
    raise AttributeError(f"module 'vistrack.policies' has no attribute {name!r}")
