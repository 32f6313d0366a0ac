"""Helpers for the batched-policy tests (not a test module): random batch states, side-by-side play."""

from __future__ import annotations

import dataclasses

import numpy as np

from vistrack.envs import BatchTrackingEnv, BatchWorldState
from vistrack.envs.tracking import TrackingEnv
from vistrack.policies import make, make_batch
from vistrack.policies.batch import episode_seed
from vistrack.policies.map_corners import MapCorners, edge_clearance, inside_obstacle

MAPS = {
    "corner-30": {"map": "corner", "map_params": {"wedge_deg": 30}},
    "corner-90": {"map": "corner"},
    "corner-150": {"map": "corner", "map_params": {"wedge_deg": 150}},
    "pillars": {"map": "pillars"},
    "office": {"map": "office"},
    "random-0": {"map": "random", "map_seed": 0},
    "random-3": {"map": "random", "map_seed": 3, "n_obstacles": 10},
}
"""Every built-in map (the corner map at three wedge angles, random at two seeds)."""


def random_state(env: BatchTrackingEnv, rng: np.random.Generator, *, visible_only: bool = False) -> BatchWorldState:
    """A snapshot of `env` (reset) with every agent moved to a random free point of the map (and
    random velocities, times and episodes): states no policy history would give."""
    base = env.world_state()
    b, a = base.positions.shape[:2]
    mc = MapCorners.of(env.map)
    box = env.map.bounds or (-10.0, -10.0, 10.0, 10.0)
    r = env.config.radius
    pos = np.empty((b, a, 2))
    filled = np.zeros((b, a), dtype=bool)
    while not filled.all():
        cand = rng.uniform(np.add(box[:2], r), np.subtract(box[2:], r), size=(b, a, 2))
        ok = ~inside_obstacle(cand.reshape(-1, 2), mc) & (edge_clearance(cand.reshape(-1, 2), mc) >= r)
        take = ok.reshape(b, a) & ~filled
        pos[take] = cand[take]
        filled |= take
    los = env._los(pos)
    if visible_only:  # keep the worlds where the evader is seen; the others copy a seen one
        seen = los[:, -1, :-1].any(axis=1)
        if seen.any():
            src = np.flatnonzero(seen)[np.arange(b) % int(seen.sum())]
            pos = np.where(seen[:, None, None], pos, pos[src])
            los = env._los(pos)
    steps = rng.integers(0, env.config.max_cycles, b)
    return dataclasses.replace(base, positions=pos, velocities=rng.uniform(-1, 1, (b, a, 2)), los=los,
                               step=steps, time=steps * env.config.dt)


def scalar_actions(name: str, agent: str, obs: np.ndarray, state: BatchWorldState, seeds: list[int],
                   **kwargs) -> np.ndarray:
    """Fresh scalar policies, reset with `seeds`, acting once on each world of `state`."""
    out = []
    for i, s in enumerate(seeds):
        p = make(name, agent, **kwargs)
        p.reset(s)
        out.append(p.act(obs[i], state.world(i)))
    return np.array(out, dtype=np.float32)


def play_side_by_side(lineup: dict[str, str], env_kwargs: dict, b: int, seed: int, steps: int,
                      use_mask: bool = True, kwargs: dict | None = None) -> dict[str, int]:
    """Play `lineup` in a batch of `b` worlds and in `b` scalar envs with scalar policies from the
    same starts, asserting equal actions (exactly) and positions every step; returns counts."""
    kwargs = kwargs or {}
    benv = BatchTrackingEnv(b, **env_kwargs)
    bobs, _ = benv.reset(seed=seed)
    batch = {a: make_batch(n, a, **kwargs.get(a, {})) for a, n in lineup.items()}
    for p in batch.values():
        p.reset(seed=seed)
    envs = [TrackingEnv(**env_kwargs) for _ in range(b)]
    sobs = [e.reset(seed=seed + i)[0] for i, e in enumerate(envs)]
    scal = [{a: make(n, a, **kwargs.get(a, {})) for a, n in lineup.items()} for _ in range(b)]
    episodes = [0] * b
    for i in range(b):
        for p in scal[i].values():
            p.reset(seed + i)
    ended = 0
    for _ in range(steps):
        bstate = benv.world_state()
        bact = {a: p.act(bobs[a], bstate) for a, p in batch.items()}
        for i, e in enumerate(envs):
            s = e.world_state()
            np.testing.assert_array_equal(bstate.positions[i], np.array([s.positions[a] for a in e.possible_agents]))
            for a, p in scal[i].items():
                np.testing.assert_array_equal(bobs[a][i], sobs[i][a])
                got = p.act(sobs[i][a], s)
                assert np.array_equal(bact[a][i], got), (a, i, bact[a][i], got)
            sobs[i], _, term, trunc, _ = e.step({a: bact[a][i] for a in e.possible_agents})
            if not e.agents:
                episodes[i] += 1
                ended += 1
                sobs[i] = e.reset()[0]
                for p in scal[i].values():
                    p.reset(episode_seed(seed + i, episodes[i]))
        bobs, _, _, _, infos = benv.step(bact)
        if use_mask:
            for a, p in batch.items():
                p.reset(mask=infos[a]["_final"])
    return {"episodes_ended": ended}
