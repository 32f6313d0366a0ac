"""Per-world horizons of `BatchTrackingEnv`: ``reset(options={"max_cycles": m})``.

Reference: world i is `TrackingEnv(max_cycles=m[i])` reset with seed s + i and stepped with the
same actions: observations (whose elapsed-fraction entry is step / m[i]), truncation step and
rewards equal row by row; auto-reset keeps each world's horizon; bad horizons raise naming the world.
"""

from __future__ import annotations

import numpy as np
import pytest

from vistrack.envs.batch import BatchTrackingEnv
from vistrack.envs.tracking import TrackingEnv

HORIZONS = np.array([3, 17, 1, 40, 9, 25])


def _play_scalar(seed: int, horizon: int, actions: np.ndarray) -> list[tuple]:
    env = TrackingEnv(map="pillars", max_cycles=int(horizon))
    obs, _ = env.reset(seed=seed)
    out = []
    for t in range(len(actions)):
        if not env.agents:
            break
        obs, rew, term, trunc, _ = env.step({"pursuer_0": actions[t, 0], "evader_0": actions[t, 1]})
        out.append((obs, rew, term, trunc))
    return out


@pytest.mark.parametrize("autoreset", [False, True])
def test_world_i_is_the_scalar_env_with_its_own_horizon(autoreset: bool) -> None:
    b = len(HORIZONS)
    rng = np.random.default_rng(3)
    actions = rng.uniform(-1, 1, size=(45, b, 2, 2))
    env = BatchTrackingEnv(b, map="pillars", autoreset=autoreset)
    obs, _ = env.reset(seed=10, options={"max_cycles": HORIZONS})
    assert env.world_max_cycles.tolist() == HORIZONS.tolist()
    assert np.array_equal(obs["evader_0"][:, 4], np.zeros(b, dtype=np.float32))
    batch = []
    for t in range(actions.shape[0]):
        obs, rew, term, trunc, infos = env.step({"pursuer_0": actions[t, :, 0], "evader_0": actions[t, :, 1]})
        batch.append((obs, rew, term, trunc, infos))
    truncated_somewhere = False
    for i in range(b):
        ref = _play_scalar(10 + i, HORIZONS[i], actions[:, i])
        for t, (obs_s, rew_s, term_s, trunc_s) in enumerate(ref):
            obs_b, rew_b, term_b, trunc_b, _ = batch[t]
            for a in ("pursuer_0", "evader_0"):
                assert np.array_equal(obs_b[a][i], obs_s[a]) or (autoreset and (term_s[a] or trunc_s[a])), (i, t, a)
                assert rew_b[a][i] == rew_s[a] and term_b[a][i] == term_s[a] and trunc_b[a][i] == trunc_s[a], (i, t)
        truncated_somewhere |= bool(ref[-1][3]["evader_0"])
        end = len(ref)
        assert end <= HORIZONS[i]
        if autoreset and end < actions.shape[0]:  # the world's next episode keeps its horizon
            assert batch[end - 1][4]["evader_0"]["_final"][i]
    assert truncated_somewhere  # some world did reach its own horizon
    assert env.world_max_cycles.tolist() == HORIZONS.tolist()


def test_a_masked_reset_sets_only_the_masked_worlds_and_an_int_sets_them_all() -> None:
    env = BatchTrackingEnv(4, map="pillars", autoreset=False)
    env.reset(seed=0)
    assert env.world_max_cycles.tolist() == [env.max_cycles] * 4
    env.reset(options={"max_cycles": 7})
    assert env.world_max_cycles.tolist() == [7] * 4
    mask = np.array([True, False, True, False])
    env.reset(options={"reset_mask": mask, "max_cycles": np.array([2, 3, 4, 5])})
    assert env.world_max_cycles.tolist() == [2, 7, 4, 7]
    for _ in range(2):
        _, _, _, trunc, _ = env.step({"pursuer_0": np.zeros((4, 2)), "evader_0": np.zeros((4, 2))})
    assert trunc["evader_0"].tolist() == [True, False, False, False]


@pytest.mark.parametrize("bad, says", [(np.array([3, 0, 2]), "world 1 must be >= 1"),
                                       (np.array([3, 2]), "must be an int >= 1 or (3,) ints"),
                                       (np.array([1.5, 2.0, 3.0]), "must be an int >= 1 or (3,) ints"),
                                       (0, "world 0 must be >= 1")])
def test_bad_horizons_raise_and_change_nothing(bad: object, says: str) -> None:
    env = BatchTrackingEnv(3, map="pillars", autoreset=False)
    env.reset(seed=0, options={"max_cycles": 5})
    before = env.world_state()
    with pytest.raises(ValueError, match=__import__("re").escape(says)):
        env.reset(options={"max_cycles": bad})
    assert env.world_max_cycles.tolist() == [5, 5, 5]
    assert np.array_equal(env.world_state().positions, before.positions)
