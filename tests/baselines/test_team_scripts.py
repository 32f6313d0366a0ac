"""The team measuring scripts: the oracle's rollouts predict the play, the GIF captions fit one line.

`scripts/team_oracle.py` plans by copying worlds into a rollout batch (`load`) and playing them
forward; its bound is only as good as that copy. Checked here against the real batch: from
mid-episode states, a rollout of `team-field-time` against a scripted evader gives, world by
world, the positions and the escape step that the original batch reaches by playing on.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from tests.baselines.script_helpers import load_script
from vistrack.envs import BatchTrackingEnv
from vistrack.policies import make_batch

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("evader", ["team-split", "to-corner"])
def test_oracle_rollout_predicts_the_play(evader):
    oracle = load_script("team_oracle")
    b, warm, horizon = 24, 15, 40
    env = BatchTrackingEnv(b, map="pillars", n_pursuers=2, autoreset=False, max_cycles=warm + horizon)
    obs, _ = env.reset(seed=list(range(b)))
    pols = {a: make_batch(oracle.TEAM if a.startswith("pursuer") else evader, a) for a in env.possible_agents}
    for p in pols.values():
        p.reset(seed=0)
    for _ in range(warm):
        state = env.world_state()
        obs = env.step({a: p.act(obs[a], state) for a, p in pols.items()})[0]
    live = np.flatnonzero(~env.done)
    start = env.world_state().positions[live]
    # the original worlds play on with velocities from their history; the copies start at rest
    roll = oracle.rollout_env("pillars", 2, len(live), horizon)
    survived, _ = oracle.rollout(roll, start, evader, None, 0, horizon)
    ended_at = np.full(b, horizon)
    for t in range(horizon):
        state = env.world_state()
        obs = env.step({a: p.act(obs[a], state) for a, p in pols.items()})[0]
        esc = env.world_state().escaped[:, 0] & (ended_at == horizon)
        ended_at[esc] = t + 1
    assert len(live) > 10 and (survived < horizon).any()       # some escapes, so the check can fail
    np.testing.assert_array_equal(survived, ended_at[live])
    np.testing.assert_array_equal(roll.pos, env.pos[live])


def test_oracle_plans_only_two_by_one():
    import subprocess

    got = subprocess.run([sys.executable, str(ROOT / "scripts" / "team_oracle.py"), "--setting", "pillars:3x2",
                          "--report"], capture_output=True, text=True)
    assert got.returncode == 2 and "plans 2 x 1 settings" in got.stderr and "Traceback" not in got.stderr


@pytest.mark.parametrize("pursuer", ["team-field-time", "field-time"])
@pytest.mark.parametrize("what", ["kept 30 s", "lost at 12.3 s"])
def test_gif_caption_fits_one_line(pursuer, what):
    from vistrack.baselines.figures.episode_gif import wrap

    figures = load_script("team_figures")
    for seed in (7, 111, 1999):
        cap = figures.caption(seed, pursuer, what)
        assert len(wrap(cap, figures.WIDTH - 6)) == 1, cap
        assert cap.endswith(what) and pursuer in cap
