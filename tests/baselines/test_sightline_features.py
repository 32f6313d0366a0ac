"""The sight-line features of `ScaledObs`, checked against shapely on the exact world state.

The features are computed inside the network from the observation (relative positions /L);
the reference here takes the players and the listed vertices from the env's `WorldState`
(metres) and measures with shapely: the vertex's distance to the sight segment, its signed
distance to the sight line (shapely distance to the infinite line, signed by the side), the
foot's position along the segment (shapely's `project`), the unit vector to the vertex.
"""

from __future__ import annotations

import numpy as np
import pytest
import shapely

from vistrack.baselines.sb3.single_agent import EvaderEnv


def _reference(p: np.ndarray, e: np.ndarray, v: np.ndarray, length: float) -> np.ndarray:
    seg = shapely.LineString([e, p])
    d = (p - e) / np.linalg.norm(p - e)
    far = shapely.LineString([e - 1e3 * d, e + 1e3 * d])
    pt = shapely.Point(v)
    side = np.sign(d[0] * (v - e)[1] - d[1] * (v - e)[0])
    perp = side * far.distance(pt) / length
    along = (far.project(pt) - 1e3) / seg.length
    gap = seg.distance(pt) / length
    to_v = (v - e) / np.linalg.norm(v - e)
    return np.array([5.0 * perp, np.clip(along, -4, 4), 5.0 * gap, *to_v])


@pytest.mark.parametrize("map_name, seed", [("pillars", 0), ("pillars", 7), ("office", 3), ("corner", 1)])
def test_sightline_features_match_shapely_on_the_world_state(map_name, seed):
    import torch

    from vistrack.baselines.sb3.adapters import observation_signature
    from vistrack.baselines.sb3.features import (
        SIGHTLINE_PER_CORNER,
        ScaledObs,
        observation_scale,
        sightline_indices,
    )

    kw = {"map": map_name}
    sig = observation_signature(kw, "evader_0")
    line = sightline_indices(sig["layout"])
    assert line is not None and line[2] == 4
    view = EvaderEnv(pursuer="greedy", **kw)
    obs, _ = view.reset(seed=seed)
    for _ in range(5):  # a few steps in, so velocities and positions are generic
        obs, *_ = view.step(np.array([0.3, -0.5]))
    state = view.world_state()
    p = np.asarray(state.positions["pursuer_0"], float)
    e = np.asarray(state.positions["evader_0"], float)
    length = float(np.linalg.norm(p - e) / np.linalg.norm(obs[line[0]:line[0] + 2]))  # the map size L
    corners = obs[line[1]:line[1] + 2 * line[2]].reshape(-1, 2).astype(float) * length + e  # listed vertices, m
    # the listed vertices are convex obstacle vertices of the map (the observation's own claim)
    all_v = np.concatenate([np.asarray(o) for o in view.map.obstacles])
    for v in corners:
        assert np.min(np.hypot(*(all_v - v).T)) < 1e-4
    extractor = ScaledObs(view.observation_space, observation_scale(sig["layout"]), sightline=line)
    feats = extractor(torch.as_tensor(obs[None])).numpy()[0].astype(float)
    assert feats.shape == (sig["shape"][0] + SIGHTLINE_PER_CORNER * 4,) == (extractor.features_dim,)
    got = feats[sig["shape"][0]:].reshape(4, SIGHTLINE_PER_CORNER)
    for k, v in enumerate(corners):
        np.testing.assert_allclose(got[k], _reference(p, e, v, length), atol=2e-4)


def test_sightline_features_are_finite_for_zero_observations_and_checked():
    import gymnasium as gym
    import torch

    from vistrack.baselines.sb3.features import ScaledObs

    space = gym.spaces.Box(-1, 1, (34,), np.float32)
    ext = ScaledObs(space, [1.0] * 34, sightline=[5, 26, 4])
    assert np.all(np.isfinite(ext(torch.zeros(3, 34)).numpy()))
    with pytest.raises(ValueError, match="sightline"):
        ScaledObs(space, [1.0] * 34, sightline=[5, 30, 4])
    with pytest.raises(ValueError, match="sightline"):
        ScaledObs(space, [1.0] * 34, sightline=[5, 26])


def test_a_run_with_sightline_features_records_them_and_the_model_reloads(tmp_path):
    from vistrack.baselines.sb3.adapters import load_model
    from vistrack.baselines.sb3.train import TrainConfig, train

    cfg = TrainConfig(role="evader", against=("greedy",), map="pillars", steps=256, n_envs=4, eval_every=0,
                      checkpoint_every=0, final_eval_episodes=2, hyper={"n_steps": 64, "batch_size": 64},
                      obs_sightline=True)
    assert TrainConfig(role="pursuer", against=("random",)).obs_sightline is False
    res = train(cfg, tmp_path / "run", progress=False)
    assert res.sidecar["obs_sightline"] is True
    model, _ = load_model(res.model_path)
    ext = model.policy.features_extractor
    assert ext.sightline is not None and ext.features_dim == 34 + 20
