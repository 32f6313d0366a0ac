"""The shipped learned models: registered by name, loadable, matching today's env, reproducible specs."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from vistrack.baselines.cli.main import main, parse  # noqa: E402
from vistrack.baselines.sb3.adapters import live_env_kwargs, observation_signature, read_sidecar  # noqa: E402
from vistrack.baselines.sb3.shipped import MODELS_DIR, POPULATION_SHIPPED, SHIPPED, shipped_models  # noqa: E402
from vistrack.envs.errors import InputError  # noqa: E402
from vistrack.policies.play import play  # noqa: E402
from vistrack.policies.registry import entries, make  # noqa: E402

NAMES = [s.name for s in SHIPPED]
ALL = [*SHIPPED, *POPULATION_SHIPPED]  # `vistrack train` specs and `vistrack population` specs
ALL_NAMES = [s.name for s in ALL]


def test_every_spec_has_a_shipped_model_and_nothing_else_is_shipped():
    assert sorted(p.stem for p, _ in shipped_models()) == sorted(ALL_NAMES)
    for path, _ in shipped_models():
        assert path.stat().st_size < 650_000, f"{path.name} is too large to ship"  # [128, 128] + sight-line features: 618 KB


@pytest.mark.parametrize("spec", SHIPPED, ids=NAMES)
def test_sidecar_matches_its_spec_and_the_installed_env(spec):
    meta = read_sidecar(MODELS_DIR / f"{spec.name}.zip")
    assert (meta["role"], meta["map"], tuple(meta["opponents"]), meta["seed"]) == \
        (spec.role, spec.map, spec.against, spec.seed)
    rollout = meta["n_envs"] * meta["hyper"]["n_steps"]  # PPO learns in whole rollouts
    assert spec.steps <= meta["steps"] < spec.steps + rollout
    # the env the model was trained on still gives the same observation layout
    assert meta["observation"] == observation_signature(live_env_kwargs(meta["env_kwargs"]), meta["agent"])
    # the spec is a valid `vistrack train` command line
    _, _, args = parse(["train", *spec.argv("runs/x")])
    assert args.config.role == spec.role and args.config.steps == spec.steps


@pytest.mark.parametrize("spec", POPULATION_SHIPPED, ids=[s.name for s in POPULATION_SHIPPED])
def test_population_sidecar_matches_its_spec_and_the_installed_env(spec):
    meta = read_sidecar(MODELS_DIR / f"{spec.name}.zip")
    assert (meta["role"], meta["map"], meta["name"], meta["trained_as"]) == \
        (spec.role, spec.map, spec.name, f"ppo-pursuer-gen{spec.generations}")
    assert meta["observation"] == observation_signature(live_env_kwargs(meta["env_kwargs"]), meta["agent"])
    pop = meta["population"]  # the run's verdict, from its report
    assert pop["generations"] == spec.generations and pop["worst_case"]["episodes"] == spec.episodes
    assert tuple(meta["opponents"][:len(spec.pool or ())]) == tuple(spec.pool or ())
    residual = meta.get("residual")  # a residual pursuer's base (vistrack.baselines.sb3.residual)
    assert (residual or {}).get("base") == spec.pursuer_residual
    if residual:
        assert residual["scale"] == spec.pursuer_residual_scale


def test_shipped_models_are_listed_as_learned():
    learned = {(e.name, e.role) for e in entries() if e.kind == "learned"}
    assert {(s.name, s.role) for s in ALL} <= learned


def test_vistrack_policies_lists_them(capsys):
    assert main(["policies", "--json"]) == 0
    rows = {r["name"]: r for r in json.loads(capsys.readouterr().out)}
    for spec in ALL:
        assert rows[spec.name]["kind"] == "learned" and rows[spec.name]["role"] == spec.role


@pytest.mark.parametrize("spec", ALL, ids=ALL_NAMES)
def test_shipped_model_plays_an_episode_by_name(spec):
    meta = read_sidecar(MODELS_DIR / f"{spec.name}.zip")
    env = {**live_env_kwargs(meta["env_kwargs"]), "max_cycles": 60}
    n, m = env.get("n_pursuers", 1), env.get("n_evaders", 1)   # a team-trained model plays its team layout
    lineup = {a: "random" for a in [*(f"pursuer_{i}" for i in range(n)), *(f"evader_{k}" for k in range(m))]}
    lineup[meta["agent"]] = spec.name
    result = next(play(lineup, [0], env_kwargs=env))
    assert result.winner in ("evader", "pursuer") and result.steps <= 60
    policy = make(spec.name, meta["agent"])
    state = None
    if meta.get("residual"):  # a residual model's base acts on the world state (vistrack.baselines.sb3.residual)
        from vistrack.envs.tracking import TrackingEnv

        tracking = TrackingEnv(**env)
        tracking.reset(seed=0)
        state = tracking.world_state()
        with pytest.raises(InputError, match="world state"):
            policy.act(np.zeros(meta["observation"]["shape"], dtype=np.float32), None)
    action = policy.act(np.zeros(meta["observation"]["shape"], dtype=np.float32), state)
    assert action.shape == (2,) and action.dtype == np.float32 and np.all(np.abs(action) <= 1.0)
