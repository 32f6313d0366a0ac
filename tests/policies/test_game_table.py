"""The tabulated corner game (vistrack.policies.corner.table) against the exact solve_grid."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vistrack.policies.corner import STRATEGIES, solve_grid
from vistrack.policies.corner.geometry import mirror_matrix
from vistrack.policies.corner.table import table

CASES = [(math.pi / 2, 0.8), (0.7, 1.2), (2.3, 0.5)]


def configs(theta: float, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    top = 2 * math.pi - theta
    ang_p, ang_e = rng.uniform(0, top, n), rng.uniform(0, top, n)
    r_e = rng.uniform(0.5, 8.0, n)
    r_p = r_e * np.exp(rng.uniform(math.log(1 / 20), math.log(20), n))
    return (r_p[:, None] * np.c_[np.cos(ang_p), np.sin(ang_p)],
            r_e[:, None] * np.c_[np.cos(ang_e), np.sin(ang_e)])


@pytest.mark.parametrize("theta, ratio", CASES, ids=[f"{math.degrees(t):.0f}deg-a{a}" for t, a in CASES])
def test_table_close_to_exact(theta, ratio):
    p, e = configs(theta, 4000, seed=7)
    exact = solve_grid(p, e, wedge_angle=theta, v_p=1.0, v_e=ratio)
    t, h = table(theta, ratio).query(p, e, v_e=ratio)
    hidden = exact.code == STRATEGIES.index("hidden")
    assert ((t == 0) == hidden).all()  # hidden is decided exactly, never interpolated
    star = exact.code == STRATEGIES.index("star")
    assert np.isinf(t[star]).all()
    live = ~hidden & ~star
    # finite vs pursuer win is never interpolated: cells that straddle it are solved exactly
    assert (np.isinf(t[live]) == np.isinf(exact.time[live])).mean() >= 0.999
    fin = live & np.isfinite(t) & np.isfinite(exact.time)
    rel = np.abs(t[fin] - exact.time[fin]) / exact.time[fin]
    assert (rel < 0.01).mean() > 0.99 and rel.max() < 0.1
    ang = np.degrees(np.arccos(np.clip(np.sum(h[live] * exact.heading[live], axis=1), -1, 1)))
    assert (ang <= 5.0).mean() >= 0.995 and (ang <= 2.0).mean() >= 0.99
    assert np.hypot(*h[live].T) == pytest.approx(np.ones(live.sum()))


def test_cells_across_a_jump_are_solved_exactly():
    """A start whose grid cell straddles the race won / lost boundary gets solve_grid's own answer,
    not an interpolation (which gave a finite T of hundreds of seconds where T* = inf)."""
    theta, ratio = math.pi / 2, 0.8
    p, e = configs(theta, 4000, seed=11)
    tab = table(theta, ratio)
    exact = solve_grid(p, e, wedge_angle=theta, v_p=1.0, v_e=ratio)
    t_near, _ = tab.query(p, e, v_e=ratio, exact_unsure=False)
    t, h = tab.query(p, e, v_e=ratio)
    changed = ~((t == t_near) | (np.isinf(t) & np.isinf(t_near)))
    assert changed.sum() >= 20  # the sample reaches such cells
    assert t[changed] == pytest.approx(exact.time[changed], rel=1e-12)
    assert h[changed] == pytest.approx(np.nan_to_num(exact.heading[changed]), abs=1e-12)
    sure = tab.surely_wins(p, e)
    assert np.isinf(exact.time[sure]).all()


@pytest.mark.parametrize("name", ["pillars", "office"])
def test_field_headings_match_the_exact_field(name):
    """The goal: the pursuit fields' headings from the table within 5 deg of exact=True in >= 99%
    of states (the env's seeded random starts; scripts/field_table_accuracy.py reports more)."""
    from vistrack.envs.tracking import TrackingEnv
    from vistrack.policies.fields import field_headings
    from vistrack.policies.map_corners import MapCorners

    env = TrackingEnv(map=name)
    errs = []
    for seed in range(150):
        env.reset(seed=1000 + seed)
        st = env.world_state()
        p, e = st.positions["pursuer_0"], st.positions["evader_0"]
        mc = MapCorners.of(st.map)
        for w in ("time", "distance"):
            a, _ = field_headings(mc, p[None], e, v_p=1.0, v_e=0.8, weighting=w)
            b, _ = field_headings(mc, p[None], e, v_p=1.0, v_e=0.8, weighting=w, exact=True)
            errs.append(math.degrees(math.acos(float(np.clip(a[0] @ b[0], -1.0, 1.0)))))
    assert np.mean(np.array(errs) <= 5.0) >= 0.99, sorted(errs)[-10:]


def test_scale_invariance_and_speed():
    theta, ratio = math.pi / 2, 0.8
    p, e = configs(theta, 200, seed=3)
    t1, h1 = table(theta, ratio).query(p, e, v_e=ratio)
    t2, h2 = table(theta, ratio).query(3 * p, 3 * e, v_e=ratio)
    fin = np.isfinite(t1)
    assert t2[fin] == pytest.approx(3 * t1[fin], rel=1e-9)
    assert h2 == pytest.approx(h1, abs=1e-9)
    t3, _ = table(theta, ratio).query(p, e, v_e=2 * ratio)  # same ratio (v_p implied): half the time
    assert t3[fin] == pytest.approx(t1[fin] / 2)


def test_lower_region_by_mirror_symmetry():
    theta, ratio = 1.1, 0.9
    m = mirror_matrix(theta)  # reflection across the wedge bisector
    p, e = configs(theta, 300, seed=5)
    t1, h1 = table(theta, ratio).query(p, e, v_e=ratio)
    t2, h2 = table(theta, ratio).query(p @ m.T, e @ m.T, v_e=ratio)
    assert t2 == pytest.approx(t1, rel=1e-9)
    assert h2 == pytest.approx(h1 @ m.T, abs=1e-9)
