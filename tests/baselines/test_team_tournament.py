"""Team settings in tournaments: the config keys, the rows, and the team leaderboard's numbers
recomputed from the rows by hand (scipy's t quantile)."""

from __future__ import annotations

import math
import statistics

import pytest
from scipy import stats as sstats

from vistrack.baselines.reports.tournament_report import write_report
from vistrack.baselines.tournament import tournament_config as tconfig
from vistrack.baselines.tournament.runner import run_tournament
from vistrack.baselines.tournament.store import RESULTS, read_rows
from vistrack.baselines.tournament.team_stats import team_stats

TEAM = {
    "episodes": 3, "dt": 0.1, "max_cycles": 60, "workers": 1, "gifs": 1,
    "policies": {"pursuers": ["team-field-time", "greedy"], "evaders": ["random", "to-corner"]},
    "maps": [{"name": "office", "n_pursuers": 2, "n_evaders": 2}, {"name": "pillars"}],
}


def test_config_keys_labels_and_identity():
    cfg = tconfig.from_dict(TEAM)
    team, solo = cfg.maps
    assert (team.label, team.n_pursuers, team.n_evaders, team.team) == ("office-2x2", 2, 2, True)
    assert solo.label == "pillars" and not solo.team
    ids = cfg.identity()["maps"]
    assert ids[0]["n_pursuers"] == 2 and "n_pursuers" not in ids[1]  # 1 x 1 maps hash as before
    assert team.lineup("a", "b") == {"pursuer_0": "a", "pursuer_1": "a", "evader_0": "b", "evader_1": "b"}
    with pytest.raises(ValueError, match="n_evaders"):
        tconfig.from_dict({**TEAM, "maps": [{"name": "office", "n_evaders": 0}]})
    with pytest.raises(ValueError, match="finite"):
        tconfig.from_dict({**TEAM, "maps": [{"name": "corner", "n_pursuers": 2, "starts": "finite"}]})


def test_team_rows_and_leaderboard(tmp_path):
    cfg = tconfig.from_dict(TEAM)
    run_tournament(cfg, tmp_path, progress=False)
    rows = [r for r in read_rows(tmp_path / RESULTS) if r["map"] == "office-2x2"]
    assert len(rows) == 2 * 2 * 3
    for r in rows:
        assert set(r["start"]) == {"pursuer_0", "pursuer_1", "evader_0", "evader_1"}
        assert set(r["evader_times"]) == {"evader_0", "evader_1"} and r["t_star"] is None
        assert r["tracking_time"] == pytest.approx(statistics.fmean(r["evader_times"].values()))
    rep = write_report(tmp_path, config=cfg, workers=1)
    assert rep.team_leaderboard is not None and rep.team_leaderboard.exists()
    assert "team_leaderboard.md" in rep.leaderboard_md.read_text()
    horizon = cfg.horizon
    for s in team_stats(read_rows(tmp_path / RESULTS), horizon, ["office-2x2"]):
        mine = [r for r in rows if (r["pursuer"], r["evader"]) == (s.pursuer, s.evader)]
        first = [min([t for e, t in r["evader_times"].items() if r["escaped"][e]] or [horizon]) for r in mine]
        kept = [sum(not g for g in r["escaped"].values()) / 2 for r in mine]
        for got, xs, top in ((s.first_loss, first, horizon), (s.still_tracked, kept, 1.0)):
            mean = statistics.fmean(xs)
            half = sstats.t.ppf(0.975, len(xs) - 1) * statistics.stdev(xs) / math.sqrt(len(xs))
            assert got == pytest.approx((mean, max(mean - half, 0.0), min(mean + half, top)))
    assert rep.gifs  # the team setting's GIF renders with every agent


def test_shipped_team_config_plays_the_learned_team_evader_on_its_settings_only(tmp_path):
    from pathlib import Path

    cfg = tconfig.load(Path(__file__).parents[2] / "configs" / "teams.toml")
    assert [m.label for m in cfg.maps] == ["pillars-2x1", "office-2x1", "pillars-3x2", "office-3x2"]
    learned = next(e for e in cfg.evaders if e.name == "ppo-evader-team-field-time")
    assert learned.maps == ("pillars-2x1", "office-2x1")
    small = tconfig.from_dict({"episodes": 2, "max_cycles": 40, "workers": 1, "gifs": 0,
                               "policies": {"pursuers": ["team-field-time"],
                                            "evaders": [{"name": learned.name, "maps": ["pillars-2x1"]}]},
                               "maps": [{"name": "pillars", "n_pursuers": 2}, {"name": "pillars", "n_pursuers": 3,
                                                                               "n_evaders": 2}]})
    run_tournament(small, tmp_path, progress=False)
    rows = read_rows(tmp_path / RESULTS)
    assert {r["map"] for r in rows} == {"pillars-2x1"} and len(rows) == 2   # not played where it does not fit
