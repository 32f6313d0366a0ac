"""PettingZoo conformance (parallel, AEC, seeding, rendering) and the registries."""

from __future__ import annotations

import subprocess
import sys
import warnings

import numpy as np
import pettingzoo
import pytest
from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test, render_test

from vistrack.envs import tracking_v0
from vistrack.envs.tracking import TrackingEnv

MAPS = ["corner", "pillars", "office", "random"]


@pytest.mark.parametrize("map_name", MAPS)
def test_parallel_api(map_name):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # PettingZoo reports API slips as warnings
        parallel_api_test(tracking_v0.parallel_env(map=map_name, n_rays=8), num_cycles=300)


def test_parallel_api_two_pursuers():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        parallel_api_test(tracking_v0.parallel_env(map="office", n_pursuers=2), num_cycles=200)


@pytest.mark.parametrize("map_name", ["corner", "office"])
def test_aec_api(map_name):
    api_test(tracking_v0.env(map=map_name, n_rays=8), num_cycles=200)


@pytest.mark.parametrize("map_name", ["pillars", "random"])
def test_parallel_seed(map_name):
    parallel_seed_test(lambda: tracking_v0.parallel_env(map=map_name, n_rays=8), num_cycles=200)


def test_render_modes():
    render_test(lambda render_mode=None: tracking_v0.env(map="pillars", render_mode=render_mode))


def test_metadata_and_spaces():
    env = tracking_v0.parallel_env(n_pursuers=2, n_rays=12, n_corners=3)
    assert tracking_v0.raw_env is TrackingEnv
    assert env.metadata["name"] == "tracking_v0" and env.metadata["render_modes"] == ["human", "rgb_array"]
    assert env.possible_agents == ["pursuer_0", "pursuer_1", "evader_0"]
    dim = 5 + 5 * 2 + 12 + 2 * 3
    for a in env.possible_agents:
        assert env.observation_space(a).shape == (dim,) and env.observation_space(a).dtype == np.float32
        assert env.action_space(a).shape == (2,)
        assert env.observation_space(a) is env.observation_space(a)
    assert env.observation_space("pursuer_0") is not env.observation_space("evader_0")
    obs, _ = env.reset(seed=0)
    assert all(env.observation_space(a).contains(o) for a, o in obs.items())
    assert env.state_space.contains(env.state()) and env.state().shape == (4 * 3 + 1 + 2,)


HAS_REGISTRY = hasattr(pettingzoo, "register")  # PettingZoo >= 1.27; 1.26 has none


@pytest.mark.skipif(not HAS_REGISTRY, reason="this PettingZoo has no registry (1.26)")
def test_pettingzoo_registry():
    par = pettingzoo.make("parallel", "vistrack/tracking-v0", map="corner", v_e=0.5)
    assert isinstance(par, TrackingEnv) and par.config.v_e == 0.5
    aec = pettingzoo.make("aec", "vistrack/tracking-v0", map="office")
    aec.reset(seed=0)
    assert aec.agent_selection == "pursuer_0"
    capped = pettingzoo.make("parallel", "vistrack/tracking-v0", max_cycles=7)
    assert capped.max_cycles == 7


def test_import_works_on_a_pettingzoo_without_registry():
    """PettingZoo 1.26 (AgileRL's) has no register/make: importing vistrack.envs must still work.

    Simulated here by removing them before the import; scripts/check_clients.py runs the env
    tests on a real pettingzoo 1.26.1 too.
    """
    code = ("import pettingzoo\n"
            "for name in ('register', 'make', 'parallel_registry', 'aec_registry'):\n"
            "    if hasattr(pettingzoo, name): delattr(pettingzoo, name)\n"
            "import vistrack.envs\n"
            "from vistrack.envs import registration, tracking_v0\n"
            "assert registration.register_pettingzoo_envs() is False\n"
            "env = tracking_v0.parallel_env(map='office')\n"
            "env.reset(seed=0)\n"
            "print('ok')\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"


def test_importing_envs_registers_but_imports_no_baselines():
    code = ("import sys, gymnasium, pettingzoo, vistrack.envs\n"
            "assert 'vistrack/tracking-v0' in pettingzoo.parallel_registry\n"
            "assert 'vistrack/Evader-v0' not in gymnasium.registry  # baselines registers it\n"
            "assert not any(m.startswith('vistrack.baselines') or m.startswith('vistrack.policies') "
            "or m == 'pygame' for m in sys.modules), sorted(m for m in sys.modules if 'vistrack' in m)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
