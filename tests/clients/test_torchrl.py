"""TorchRL's own PettingZooWrapper on the env, with no adapter: specs, and an auto-resetting
rollout across episode ends replayed step by step on a bare env (3 pursuers)."""

from __future__ import annotations

import numpy as np
import pytest

from tests.clients.needs import client
from vistrack.envs import tracking_v0
from vistrack.envs.infos import WINNER_EVADER, WINNER_NONE, WINNER_PURSUER
from vistrack.envs.tracking import TrackingEnv

client("torchrl")
import torch  # noqa: E402
from torchrl.envs.libs.pettingzoo import PettingZooWrapper  # noqa: E402
from torchrl.envs.utils import check_env_specs  # noqa: E402

pytestmark = pytest.mark.filterwarnings("ignore:PettingZoo in TorchRL is tested:UserWarning")

KW = {"map": "pillars", "n_pursuers": 3, "max_cycles": 60, "v_p": 0.5, "v_e": 8.0}  # escapes happen
GROUPS = {"pursuer": ["pursuer_0", "pursuer_1", "pursuer_2"], "evader": ["evader_0"]}
INFO_KEYS = {"visible", "time", "winner", "broke_at"}


def wrapped(seed: int) -> PettingZooWrapper:
    return PettingZooWrapper(env=tracking_v0.parallel_env(**KW), seed=seed, return_state=True)


def test_specs_pass_torchrl_check_env_specs():
    env = wrapped(seed=0)
    dim = TrackingEnv(**KW).observation_space("pursuer_0").shape[0]
    assert env.group_map == GROUPS
    for group, agents in GROUPS.items():
        assert env.observation_spec[group, "observation"].shape == (len(agents), dim)
        assert set(env.observation_spec[group, "info"].keys()) == INFO_KEYS
        assert env.observation_spec[group, "info", "broke_at"].shape == (len(agents), 2)
    assert env.observation_spec["state"].shape == (4 * 4 + 1 + 3,)
    check_env_specs(env, seed=0)  # a real rollout's data against every declared spec


def zigzag_evader():
    """A rollout policy: the pursuers wander, the evader runs straight, turning every 15 steps."""
    calls = [0]
    direction = torch.zeros(1, 2)

    def policy(td):
        if calls[0] % 15 == 0:
            direction.copy_(2 * torch.rand(1, 2) - 1)
        calls[0] += 1
        td.set(("pursuer", "action"), 2 * torch.rand(3, 2) - 1)
        td.set(("evader", "action"), direction.clone())
        return td
    return policy


def test_auto_resetting_rollout_matches_a_bare_env_step_by_step():
    torch.manual_seed(0)
    env = wrapped(seed=7)
    steps = 600
    td = env.rollout(steps, policy=zigzag_evader(), break_when_any_done=False)
    assert td.batch_size == (steps,)

    raw = TrackingEnv(**KW)
    raw.reset(seed=7)                    # the wrapper's own reset in its constructor
    obs, infos = raw.reset()             # rollout() resets once more, without a seed
    endings = []
    for t in range(steps):
        now, nxt = td[t], td[t]["next"]
        check_group_data(now, obs, infos)
        actions = {a: now[g, "action"][i].numpy() for g, agents in GROUPS.items() for i, a in enumerate(agents)}
        obs, rew, term, trunc, infos = raw.step(actions)
        check_group_data(nxt, obs, infos)
        for g, agents in GROUPS.items():
            for i, a in enumerate(agents):
                assert float(nxt[g, "reward"][i]) == np.float32(rew[a])
                assert bool(nxt[g, "terminated"][i]) is term[a] and bool(nxt[g, "truncated"][i]) is trunc[a]
        assert bool(nxt["done"]) is (all(term.values()) or all(trunc.values()))
        if not raw.agents:               # the episode ended: the wrapper auto-reset the env
            endings.append(infos["evader_0"]["winner"])
            obs, infos = raw.reset()
    assert len(endings) >= 5 and set(endings) == {WINNER_EVADER, WINNER_PURSUER}, endings


def check_group_data(td, obs, infos):
    """The wrapper's tensors hold exactly the bare env's observations and infos (float32)."""
    for g, agents in GROUPS.items():
        for i, a in enumerate(agents):
            assert torch.equal(td[g, "observation"][i], torch.from_numpy(obs[a]))
            info = td[g, "info"]
            assert float(info["visible"][i]) == float(infos[a]["visible"])
            assert float(info["time"][i]) == np.float32(infos[a]["time"])
            assert int(info["winner"][i]) == infos[a]["winner"]
            assert info["broke_at"][i].tolist() == pytest.approx(infos[a]["broke_at"].tolist(), abs=1e-5)
            if infos[a]["winner"] == WINNER_NONE:
                assert not info["broke_at"][i].any()
