"""What vistrack.baselines registers with the layers below it: Gymnasium ids, learned policies."""

from __future__ import annotations

import subprocess
import sys

import pytest

from vistrack.policies import registry


def test_gymnasium_ids_without_importing_vistrack_first():
    code = ("import sys, gymnasium\n"
            "env = gymnasium.make('vistrack.baselines:vistrack/Evader-v0', pursuer='greedy', map='pillars')\n"
            "obs, _ = env.reset(seed=0)\n"
            "assert env.observation_space.contains(obs)\n"
            "assert gymnasium.spec('vistrack/Pursuer-v0').entry_point.startswith('vistrack.baselines.sb3')\n"
            "print('ok')\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().endswith("ok")



def test_learned_policies_and_model_loader_come_from_baselines():
    import vistrack.baselines  # noqa: F401  (registers)

    learned = [e.name for e in registry.entries() if e.kind == "learned"]
    assert "ppo-evader-greedy" in learned
    assert ".zip" in registry._LOADERS
    with pytest.raises(ValueError, match="does not exist"):
        registry.make("nowhere/model.zip", "evader_0")


def test_policies_alone_know_no_learned_policy():
    code = ("import sys\n"
            "from vistrack.policies import registry\n"
            "assert not [e for e in registry.entries() if e.kind == 'learned']\n"
            "try:\n"
            "    registry.make('m.zip', 'evader_0')\n"
            "except ValueError as exc:\n"
            "    assert 'import vistrack.baselines' in str(exc), exc\n"
            "assert not any(m.startswith('vistrack.baselines') for m in sys.modules)\n"
            "print('ok')\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr


def test_every_pair_plays():
    """Every registered pursuer against every registered evader, learned ones included."""
    import itertools

    import vistrack.baselines  # noqa: F401  (registers the learned policies)
    from vistrack.policies.play import play
    from vistrack.policies.registry import entries

    def kwargs(*kinds):
        # Learned policies need the observation layout they were trained on (the default
        # number of rays); the others also play with a coarse scan.
        base = {"map": "pillars", "dt": 0.2, "max_cycles": 8, "n_rays": 4}
        if "learned" in kinds:
            base.pop("n_rays")
        return base

    from vistrack.baselines.layouts import shipped_layouts

    layouts = shipped_layouts()
    assert any(e.kind == "learned" for e in entries())
    played = set()
    for p, e in itertools.product(entries("pursuer"), entries("evader")):
        fixed = {layouts.get(x.name, (1, 1)) for x in (p, e) if x.kind == "learned"}  # learned: their layout
        if len(fixed) > 1:
            continue  # two learned models of different team layouts cannot share a game
        n, m = fixed.pop() if fixed else (1, 1)   # a team-trained model plays its own team layout
        lineup = {**{f"pursuer_{i}": p.name for i in range(n)}, **{f"evader_{k}": e.name for k in range(m)}}
        (r,) = play(lineup, [1], env_kwargs={**kwargs(p.kind, e.kind), "n_pursuers": n, "n_evaders": m})
        assert r.winner in ("evader", "pursuer") and 0 <= r.steps <= 8
        played.add(e.name)
        played.add(p.name)
    assert {x.name for x in entries()} <= played   # every policy played some pair
