"""Claims of the corner solver at the edges of the game: T_e (t_O), S*'s rays, losses near the end.

Every claim is checked by methods that never call the solver's own visibility code:
* ``corner_dense_check``: the reference's reduction of visibility to one polar angle, evaluated
  along the returned trajectory on dense grids in t and in alpha, with every near-zero local
  minimum refined by a bounded minimiser (a root bracket), so a loss of sight between samples
  is still found;
* ``corner_reference.reference_bounds``: the independent reachable-set solver.

Starts that end exactly at t_O = R_e / v_e are where v_e t / R_e rounds to 1 - 1e-16: the solver
used to miss the jump to S*'s ray there and claim a pursuer win (inf) for a path that ends
outside S*. The starts below were found by random search (wedges 30-150 deg, v_e / v_p in
[0.3, 1.5]); scaling the plane and both speeds keeps T* = t_O and moves the rounding around.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.policies.corner_dense_check import check_claim, first_loss, in_star
from tests.policies.corner_reference import reference_bounds
from vistrack.policies.corner import solve, solve_grid
from vistrack.policies.corner.sampling import random_game

# (wedge angle, v_e / v_p, pursuer, evader): class 2, the exit run alive until t_O outside S*.
AT_T_O = [
    (math.radians(90.3), 1.4386, (2.132399729644943, 0.26005426368654344), (-3.0107017466218546, 0.3641767348789838)),
    (1.224152977072497, 0.9304905153377405, (0.4809009881861592, -1.8026323559599715),
     (-0.6477208764164386, 1.806025233316709)),
    (0.9648950232631468, 1.4298862137755222, (1.1935292891031315, -2.1309924563086176),
     (-2.5246234396269975, 2.7495155971324055)),
    (0.7928755785918106, 0.8991334349281379, (3.2223601580567127, 1.636342280038291),
     (-3.17404233391906, -1.1151044193991653)),
    (0.9141161019394441, 0.649201649834425, (0.8811680980805867, -2.495023508447287),
     (-0.9314498826747827, 1.580479988589093)),
    (0.7857265434604154, 1.0936142919557696, (1.024363206416524, -2.747627270790337),
     (-1.880682483622864, 2.819499227102912)),
    (0.881748766951952, 0.8118848982305049, (3.216143743560023, 0.5326663625074153),
     (-2.7168648149707724, 0.0748463046821568)),
    (0.6984160237024774, 1.3364936283637845, (2.4927167359648066, 2.313989611786125),
     (-3.950839468364424, -2.666189701850894)),
    (0.9568372228596705, 1.4797617091613187, (0.30728033439748803, -0.5681296197734637),
     (-0.5397140040183267, 0.9275793707538016)),
    (1.213961514729339, 0.5409639911972972, (1.893983027163804, 0.20508935323698863),
     (-1.0234737460512122, 0.19239499290600634)),
    (0.5682322040685837, 0.43233234481902255, (0.8902122258216817, -1.745896284384287),
     (-0.687195458386127, 0.5327113365557671)),
    (1.1483637516461407, 0.6502430736609951, (4.8082112165592035, 0.06887180741534497),
     (-3.0443949288291186, 1.11969305273296)),
]
AT_T_O_IDS = [f"{math.degrees(c[0]):.1f}deg-a{c[1]:.3f}" for c in AT_T_O]


@pytest.mark.parametrize(("theta", "ratio", "p", "e"), AT_T_O, ids=AT_T_O_IDS)
def test_paths_ending_at_t_o_are_finite_and_agree_with_the_reference(theta, ratio, p, e):
    t_o = math.hypot(*e) / ratio
    s = solve(p, e, wedge_angle=theta, v_e=ratio)
    g = solve_grid(np.array(p), np.array(e), wedge_angle=theta, v_e=ratio)
    assert s.strategy == g.strategy[0] == "class2"
    assert s.time == pytest.approx(t_o, rel=1e-12)
    assert g.time[0] == pytest.approx(t_o, rel=1e-12)
    check_claim(s, e, theta, ratio)
    ref = reference_bounds(np.array(p), np.array(e), wedge_angle=theta, v_e=ratio, resolution=512, margin=0.0)
    assert ref.lower == pytest.approx(t_o, rel=1e-9) and ref.upper == pytest.approx(t_o, rel=1e-9), ref


@settings(max_examples=40, deadline=None)
@given(case=st.sampled_from(AT_T_O), scale=st.floats(0.2, 6.0), speed=st.floats(0.3, 3.0),
       nudge=st.floats(-1e-4, 1e-4))
def test_starts_ending_within_1e_9_of_t_o_keep_a_finite_time(case, scale, speed, nudge):
    """Scaled and slightly moved copies of the starts above: the class-2 path still ends at t_O."""
    theta, ratio, p, e = case
    p = np.array(p) * scale
    e = np.array(e) * scale * (1.0 + nudge)
    v_p, v_e = speed, ratio * speed
    t_o = float(np.hypot(*e)) / v_e
    s = solve(p, e, wedge_angle=theta, v_p=v_p, v_e=v_e)
    g = solve_grid(p, e, wedge_angle=theta, v_p=v_p, v_e=v_e)
    assert s.strategy == "class2" and math.isfinite(s.time)
    assert abs(s.time - t_o) <= 1e-9 * t_o
    assert g.time[0] == pytest.approx(s.time, rel=1e-9)
    assert not in_star(s.position(t_o), theta)  # indeed outside S* when the disc reaches O
    check_claim(s, e, theta, v_e)


def test_a_loss_of_sight_just_before_the_end_of_an_exit_is_seen():
    """The tangent exit of this start loses the disc shortly before t_O; sampling 513 times up to
    t_O missed it and claimed 3.41730 s, above the reference's upper bound."""
    p, e, theta, ratio = (2.929379371371618, 1.8849388131959584), (-2.572870680224223, -0.973620290836316), \
        0.6296972199992741, 0.8049999797272123
    s = solve(p, e, wedge_angle=theta, v_e=ratio)
    g = solve_grid(np.array(p), np.array(e), wedge_angle=theta, v_e=ratio)
    check_claim(s, e, theta, ratio)
    ref = reference_bounds(np.array(p), np.array(e), wedge_angle=theta, v_e=ratio, resolution=1024, margin=0.0)
    for t in (s.time, g.time[0]):
        assert ref.lower * (1 - 1e-3) <= t <= ref.upper * (1 + 1e-6), (t, ref)


def _random_starts(seed: int, want: str, n: int):
    """n random starts (wedges 30-150 deg, ratio 0.3-1.5, U and L) of one kind of claim."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        theta, ratio, ps, es = random_game(rng, 300)
        g = solve_grid(ps, es, wedge_angle=theta, v_e=ratio)
        finite = np.isfinite(g.time) & (g.time > 0)
        mask = {"class2-finite": (g.strategy == "class2") & finite,
                "class2-win": (g.strategy == "class2") & ~finite,
                "straight": np.isin(g.strategy, ["class1", "to_star"]) & (g.time > 0)}[want]
        for i in np.nonzero(mask)[0][:2]:
            out.append((ps[i], es[i], theta, ratio, g, i))
    return out[:n]


@pytest.mark.parametrize(("want", "n"), [("class2-finite", 30), ("class2-win", 10), ("straight", 16)])
def test_no_claimed_trajectory_loses_sight_before_its_time(want, n):
    """Dense check of solve's trajectories; solve_grid's first run (to `target`) checked the same
    way, and its time equal to solve's (whose whole path is checked)."""
    for p, e, theta, ratio, g, i in _random_starts({"class2-finite": 1, "class2-win": 2, "straight": 3}[want], want, n):
        s = solve(p, e, wedge_angle=theta, v_e=ratio)
        check_claim(s, e, theta, ratio)
        assert g.strategy[i] == s.strategy
        if math.isfinite(s.time):
            assert g.time[i] == pytest.approx(s.time, rel=1e-5)
        else:
            assert math.isinf(g.time[i])
        check_grid_run(p, e, theta, ratio, g, i)


def check_grid_run(p, e, theta, ratio, g, i) -> None:
    """solve_grid's first straight run (v_p = 1) keeps sight for as long as the grid claims it:
    class 2 until T1 (it then rides l_t), class 1 / race until T* (a win: until it arrives in S*)."""
    d = g.target[i] - p
    length = float(np.hypot(*d))

    def straight(t: float) -> np.ndarray:
        return p + d * min(t / length, 1.0) if length > 0 else p

    if g.strategy[i] == "class2":
        horizon = g.switch_time[i]
    elif math.isfinite(g.time[i]):
        horizon = g.time[i]
    else:
        horizon = length
        assert in_star(g.target[i], theta), "a winning race must end in S*"
    lost = first_loss(straight, horizon, e, wedge_angle=theta, v_e=ratio)
    assert lost >= horizon * (1 - 1e-9), (g.strategy[i], horizon, lost)
