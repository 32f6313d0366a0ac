"""play(): the shared episode loop, checked against a hand-written env loop."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

import numpy as np
import pytest

from vistrack.envs.state import WorldState
from vistrack.envs.tracking import TrackingEnv
from vistrack.policies.play import EpisodeResult, build_lineup, play
from vistrack.policies.registry import make
from vistrack.policies.starts import sample_starts

KW = {"map": "corner", "dt": 0.2, "max_cycles": 60, "n_rays": 4}


@dataclass
class Frozen:
    """Never moves."""

    agent: str

    def reset(self, seed: int | None = None) -> None:
        return None

    def act(self, obs: np.ndarray, state: WorldState) -> np.ndarray:
        return np.zeros(2, dtype=np.float32)


def _by_hand(lineup: dict, seed: int, start: dict | None) -> tuple[int, bool, np.ndarray, float]:
    """Independent loop: (steps LOS held, evader won, evader position at the end, pursuer return)."""
    env = TrackingEnv(**KW)
    pols = {a: make(n, a) if isinstance(n, str) else n for a, n in lineup.items()}
    for p in pols.values():
        p.reset(seed=seed)
    obs, _ = env.reset(seed=seed, options=start)
    ret, held = 0.0, 0
    while env.agents:
        st = env.world_state()
        obs, rew, term, _, _ = env.step({a: pols[a].act(obs[a], st) for a in env.agents})
        ret += rew["pursuer_0"]
        if any(term.values()):
            return held, True, env.world_state().positions["evader_0"], ret
        held += 1
    return held, False, env.world_state().positions["evader_0"], ret


@pytest.mark.parametrize("evader", ["tangent", "random"], ids=["tangent", "random"])
def test_matches_hand_loop(evader):
    lineup = {"pursuer_0": "random", "evader_0": evader}
    results = list(play(lineup, [0, 1, 2, 3], env_kwargs=KW))
    assert [r.seed for r in results] == [0, 1, 2, 3]
    for r in results:
        held, won, e_end, ret = _by_hand(lineup, r.seed, None)
        assert r.steps == held
        assert r.tracking_time == pytest.approx(held * KW["dt"])
        assert r.tracking_time == pytest.approx(ret)  # the env's zero-sum return is the tracking time
        assert (r.winner == "evader") == won
        if won:
            assert r.broke_at == pytest.approx(tuple(e_end))
        else:
            assert r.broke_at is None and r.steps == KW["max_cycles"]


def test_evader_escapes_from_frozen_pursuer():
    start = {"pursuer_0": (4.0, 1.0), "evader_0": (1.0, 3.0)}
    r = next(play({"pursuer_0": Frozen("pursuer_0"), "evader_0": "to-corner"}, [5], env_kwargs=KW,
                  starts={5: start}, record=True))
    assert r.winner == "evader" and r.broke_at is not None
    assert r.start == start
    from vistrack.envs.maps import load_map
    from vistrack.envs.visibility import line_of_sight

    assert not line_of_sight(r.start["pursuer_0"], r.broke_at, load_map("corner"))
    for a, traj in r.trajectory.items():
        assert traj.shape == (r.steps + 1, 2)
        assert traj[0] == pytest.approx(start[a])


def test_starts_are_exact_and_paired():
    seeds = [3, 4, 5]
    starts = sample_starts(KW, seeds)
    assert starts == sample_starts(KW, seeds)  # seeded
    env = TrackingEnv(**KW)
    env.reset(seed=4)
    assert starts[4]["evader_0"] == pytest.approx(tuple(env.world_state().positions["evader_0"]))
    a = list(play({"pursuer_0": "greedy", "evader_0": "tangent"}, seeds, env_kwargs=KW, starts=starts))
    b = list(play({"pursuer_0": "field-time", "evader_0": "tangent"}, seeds, env_kwargs=KW, starts=starts))
    assert [r.start for r in a] == [r.start for r in b] == [starts[s] for s in seeds]


def test_deterministic_and_json_rows():
    lineup = {"pursuer_0": "max-min-escape", "evader_0": "waypoints"}
    a = [r.to_row() for r in play(lineup, range(3), env_kwargs=KW)]
    b = [r.to_row() for r in play(lineup, range(3), env_kwargs=KW)]
    assert a == b
    json.dumps(a, allow_nan=False)
    rec = next(play(lineup, [0], env_kwargs=KW, record=True))
    row = rec.to_row(include_trajectory=True)
    assert len(row["trajectory"]["evader_0"]) == rec.steps + 1
    json.dumps(row, allow_nan=False)


def test_streams_lazily():
    def seeds():
        yield 0
        raise AssertionError("play asked for a second seed before the first result was used")

    gen = play({"pursuer_0": "greedy", "evader_0": "random"}, seeds(), env_kwargs=KW)
    assert isinstance(next(gen), EpisodeResult)


def test_non_finite_row_values_become_null():
    r = EpisodeResult(0, 1, math.inf, "pursuer", None, {"pursuer_0": (0.0, 1.0)})
    assert r.to_row()["tracking_time"] is None


@pytest.mark.parametrize("lineup, match", [
    ({"pursuer_0": "greedy"}, "missing"),
    ({"pursuer_0": "greedy", "evader_0": "random", "evader_1": "random"}, "unknown"),
    ({"pursuer_0": "greedy", "evader_0": 3}, "must be a policy name"),
    ({"pursuer_0": "greedy", "evader_0": Frozen("evader_7")}, "policy for 'evader_7'"),
    ({"pursuer_0": "nope", "evader_0": "random"}, "valid pursuer policies: .*greedy"),
], ids=["missing", "extra", "type", "wrong-agent", "unknown-name"])
def test_bad_lineups(lineup, match):
    with pytest.raises(ValueError, match=match):
        build_lineup(lineup, ["pursuer_0", "evader_0"])


def test_play_with_several_evaders_reports_each_evaders_time():
    env_kwargs = {"map": "office", "n_pursuers": 2, "n_evaders": 3, "v_e": 1.5, "max_cycles": 300}
    lineup = {"pursuer_0": "field-time", "pursuer_1": "field-time",
              "evader_0": "to-corner", "evader_1": "tangent", "evader_2": "random"}
    results = list(play(lineup, range(4), env_kwargs=env_kwargs, record=True))
    env = TrackingEnv(**env_kwargs)
    pols = {a: make(n, a) for a, n in lineup.items()}
    for r in results:  # replayed by hand: each evader's tracked time is its own count of seen steps
        obs, _ = env.reset(seed=r.seed)
        for p in pols.values():
            p.reset(seed=r.seed)
        seen = dict.fromkeys(r.evader_times, 0)
        while env.agents:
            state = env.world_state()
            obs, _, term, trunc, _ = env.step({a: pols[a].act(obs[a], state) for a in env.agents})
            for e in seen:
                if e in term and not term[e]:
                    seen[e] += 1
        assert r.evader_times == pytest.approx({e: k * 0.05 for e, k in seen.items()})
        assert r.tracking_time == pytest.approx(np.mean(list(r.evader_times.values())))
        gone = [e for e, g in r.escaped.items() if g]
        assert r.first_loss == pytest.approx(min(r.evader_times[e] for e in gone) if gone else 15.0)
        assert r.tracked_fraction == pytest.approx(1 - len(gone) / 3)
        assert (r.winner == "evader") == (len(gone) == 3)
        row = r.to_row()
        assert row["evader_times"] == pytest.approx(r.evader_times) and row["escaped"] == r.escaped
        assert len(r.trajectory["pursuer_0"]) == r.steps + 1
    assert any(0 < r.tracked_fraction < 1 for r in results)  # some evaders left, some stayed


def test_one_evader_rows_are_unchanged():
    (r,) = play({"pursuer_0": "greedy", "evader_0": "to-corner"}, [0], env_kwargs={"map": "pillars"})
    assert "evader_times" not in r.to_row() and r.evader_times is None
    assert r.first_loss == r.tracking_time and r.tracked_fraction == (0.0 if r.winner == "evader" else 1.0)
