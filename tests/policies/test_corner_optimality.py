"""`solve` against an independent numerical solver of the same game (corner_reference.py).

The reference never uses the paper's formulas: it propagates inner and outer polygons of the set
of pursuer positions that can still see the evader's whole reachable disc, which bracket T*
(lower: achieved by some path; upper: no path does better). The analytic solver must land in
that bracket (1% slack) and agree on finite versus infinite, on random configurations drawn per
strategy so that every class is exercised: wedge angles 30-150 deg, speed ratios 0.3-1.5,
pursuers in U and in L.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest

from tests.policies.corner_reference import reference_bounds
from vistrack.policies.corner import geometry as geo
from vistrack.policies.corner import solve, solve_grid
from vistrack.policies.corner.sampling import random_game

TOL = 0.01
CHUNKS = 12
PER_CHUNK = 10  # 120 configurations in all


@functools.cache  # the slow chunks and the coverage test draw the same lists (never mutated)
def draw_configs(seed: int, n: int) -> list[tuple[np.ndarray, np.ndarray, float, float, str]]:
    """n random configurations, cycling through the target categories."""
    rng = np.random.default_rng(seed)
    wanted = ["class2-finite", "class1", "to_star-finite", "class2-finite", "inf", "class2-finite"]
    out = []
    while len(out) < n:
        want = wanted[len(out) % len(wanted)]
        theta, a, ps, es = random_game(rng, 400)
        g = solve_grid(ps, es, wedge_angle=theta, v_e=a)
        finite = np.isfinite(g.time) & (g.time > 0)
        masks = {
            "class2-finite": (g.strategy == "class2") & finite,
            "class1": (g.strategy == "class1") & finite,
            "to_star-finite": (g.strategy == "to_star") & finite,
            "inf": np.isinf(g.time) & (g.strategy != "star"),
        }
        idx = np.nonzero(masks[want])[0]
        if len(idx):
            i = int(idx[0])
            out.append((ps[i], es[i], theta, a, want))
    return out


@pytest.mark.slow
@pytest.mark.parametrize("chunk", range(CHUNKS), ids=[f"chunk{c}" for c in range(CHUNKS)])
def test_solve_matches_independent_reference(chunk):
    tight = 0
    finite = 0
    for p, e, theta, a, want in draw_configs(1000 + chunk, PER_CHUNK):
        s = solve(p, e, wedge_angle=theta, v_e=a)
        ref = reference_bounds(p, e, wedge_angle=theta, v_e=a, resolution=768)
        where = f"{want}: p={p.tolist()} e={e.tolist()} theta={theta} a={a} solve={s.time} ref={ref}"
        if not ref.ambiguous:
            assert math.isinf(s.time) == math.isinf(ref.time), where
        if math.isfinite(s.time) and math.isfinite(ref.lower):
            finite += 1
            assert ref.lower * (1 - TOL) <= s.time <= ref.upper * (1 + TOL), where
            if math.isfinite(ref.upper) and ref.upper - ref.lower <= 0.02 * ref.upper:
                tight += 1
                assert s.time == pytest.approx(ref.time, rel=TOL), where
    # The bracket is informative: most finite cases are pinned to 2% or better.
    assert tight >= 0.8 * finite


def test_configurations_cover_both_sides_and_all_classes():
    configs = [c for chunk in range(CHUNKS) for c in draw_configs(1000 + chunk, PER_CHUNK)]
    assert len(configs) >= 100
    sides = {"U" if geo.polar(p, th)[1] < math.pi else "L" for p, _, th, _, _ in configs}
    assert sides == {"U", "L"}
    assert {c[4] for c in configs} == {"class2-finite", "class1", "to_star-finite", "inf"}
