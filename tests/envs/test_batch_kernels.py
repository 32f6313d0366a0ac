"""The batch's compiled kernels against independent references, on hostile inputs.

* The range scan (`batch.observe.scan_soa`, rays as vectors over the (E, 6, R) table) against
  `RayCaster.brute` (numpy over every (origin, segment, ray) triple): bit for bit, from random
  origins, origins on obstacle vertices and edges and a hair off them, on every built-in map.
* The LOS matrices of many worlds (`SightKernel.fill_los`) against the exact rational referee
  (`tests/envs/exact_sight.py`), on pairs through vertices and along edges.
"""

from __future__ import annotations

import numpy as np
import pytest

from tests.envs.exact_sight import exact_sees
from vistrack.envs import BatchTrackingEnv
from vistrack.envs.batch.observe import scan_soa

MAPS = [dict(map="pillars"), dict(map="office"), dict(map="corner"), dict(map="random", map_seed=3),
        dict(map="pillars", n_rays=7), dict(map="office", n_rays=1)]


def hostile_points(env: BatchTrackingEnv, rng: np.random.Generator) -> np.ndarray:
    """World points: uniform in the view box, every obstacle vertex, edge points, and those
    moved by 1e-12..1e-6 m."""
    x0, y0, x1, y1 = env._scalar._world.box
    verts = np.concatenate(env.map.obstacles) if env.map.obstacles else np.zeros((0, 2))
    edges = np.concatenate([np.roll(p, -1, axis=0) for p in env.map.obstacles]) if env.map.obstacles else verts
    f = rng.uniform(0, 1, (len(verts), 1))
    on_edge = verts + f * (edges - verts)
    base = np.concatenate([verts, on_edge, (verts + edges) / 2])
    off = base + rng.choice([-1, 1], base.shape) * 10.0 ** rng.uniform(-12, -6, base.shape)
    return np.concatenate([rng.uniform((x0, y0), (x1, y1), (3000, 2)), base, off])


@pytest.mark.parametrize("kwargs", MAPS, ids=lambda k: "-".join(str(v) for v in k.values()))
def test_scan_equals_the_numpy_brute_force_bit_for_bit(kwargs):
    env = BatchTrackingEnv(2, **kwargs)
    caster = env._scalar._observer._rays
    pn = np.ascontiguousarray(hostile_points(env, np.random.default_rng(0)) * env._scalar._observer._inv)
    out = np.empty((len(pn), caster.n_rays))
    scan_soa(pn, env._observer.soa, 1.0, out)
    want = caster.brute(pn)
    assert np.array_equal(out, want), np.argwhere(out != want)[:5]


@pytest.mark.parametrize("kwargs", MAPS[:4], ids=lambda k: "-".join(str(v) for v in k.values()))
def test_los_of_many_worlds_is_exact(kwargs):
    env = BatchTrackingEnv(2, **kwargs, n_pursuers=2)
    rng = np.random.default_rng(1)
    pts = hostile_points(env, rng)
    verts = np.concatenate(env.map.obstacles)
    # worlds of 3 agents: random points, vertices and points on the lines through two vertices
    k = 600
    a = pts[rng.integers(0, len(pts), k)]
    v1, v2 = verts[rng.integers(0, len(verts), k)], verts[rng.integers(0, len(verts), k)]
    b = np.where(rng.uniform(size=(k, 1)) < 0.5, pts[rng.integers(0, len(pts), k)], v1 + 2.0 * (v2 - v1))
    c = np.where(rng.uniform(size=(k, 1)) < 0.5, v1, v1 + 0.5 * (v2 - v1))
    pos = np.ascontiguousarray(np.stack([a, b, c], axis=1))
    los = np.zeros((k, 3, 3), dtype=bool)
    rows = np.flatnonzero(rng.uniform(size=k) < 0.8)
    env._sight.fill_los(pos, rows, env._pi, env._pj, los)
    assert env._sight.exact_rows > 0  # the exact fallback was exercised (sight lines through vertices)
    assert not los[np.setdiff1d(np.arange(k), rows)].any()  # other worlds untouched
    for w in rows:
        assert los[w].diagonal().all()
        for i, j in env._pairs:
            want = exact_sees(pos[w, i], pos[w, j], env.map.obstacles)
            assert los[w, i, j] == los[w, j, i] == want, (w, i, j, pos[w, i], pos[w, j])


def test_kernels_fall_back_to_plain_njit_where_numba_has_no_nrt_option(monkeypatch):
    """`_nrt` is private to numba: a release without it gives a warning and working kernels, not a
    failure at the first step."""
    import numba.core.cpu

    from vistrack.envs.batch import kernel as kmod

    assert kmod.NRT_OFF == {"_nrt": False}
    monkeypatch.setattr(numba.core.cpu, "CPUTargetOptions", type("OptionsWithoutNrt", (), {}))
    with pytest.warns(RuntimeWarning, match="no _nrt option"):
        options = kmod._nrt_off()
    assert options == {}
    monkeypatch.setattr(kmod, "NRT_OFF", options)

    def add_one(x):
        return x + 1

    assert kmod.kernel(add_one)(41) == 42
