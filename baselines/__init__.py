"""vistrack.baselines: SB3 training, evaluation and the stress test, tournaments, figures, the CLI.

Sub-packages: `sb3` (single-agent views, wrappers, adapters, training, shipped models),
`evaluation` (statistics, scoring, stress test, learned-policy report), `tournament`,
`figures` (all matplotlib code), `cli` (the `vistrack` command). Importing it registers what
it provides with the layers below (`plugins`: Gymnasium ids, learned policies); torch and
SB3 are imported only where a learned policy is built, loaded or trained. `make_vec_env` (an
SB3 VecEnv over the batched engine) imports SB3 when it is called.
"""

from vistrack.baselines.plugins import register as _register

_register()


def make_vec_env(role: str, against: str | list[str] | tuple[str, ...], num_envs: int, **env_kwargs: object) -> object:
    """An SB3 VecEnv of `num_envs` batched worlds, the learner `role` against the pool `against`.

    See `vistrack.baselines.sb3.batch_vec_env` (imports SB3 when called).
    """
    from vistrack.baselines.sb3.batch_vec_env import make_vec_env as make

    return make(role, against, num_envs, **env_kwargs)
