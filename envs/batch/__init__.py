"""vistrack.envs.batch: B worlds of one map stepped at once, with the scalar env's semantics.

Modules: `env` (BatchTrackingEnv, its doc page), `snapshot` (BatchWorldState), `motion`
(collide-and-slide kernels), `sight` (exact line of sight), `observe` (observations, range
scans), `outcome` (a step's episode bookkeeping), `placement` (start sampling), `rng` (per-world PCG64 streams), `jit` (the contact
primitives compiled). Imports numba (the kernels compile once per machine and are cached).
"""

from vistrack.envs.batch.env import BatchTrackingEnv
from vistrack.envs.batch.snapshot import BatchWorldState
from vistrack.envs.infos import WINNER_EVADER, WINNER_NONE, WINNER_PURSUER

__all__ = ["BatchTrackingEnv", "BatchWorldState", "WINNER_EVADER", "WINNER_NONE", "WINNER_PURSUER"]
