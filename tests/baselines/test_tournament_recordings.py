"""Batch tasks record their matchups' most telling episodes; the report's GIFs draw them instead of
replaying. Independent check: the scalar replay of every recorded row (`episode_gif.replay`) gives the
same positions and sight flags bit for bit, and the GIF files are the same bytes either way."""

from __future__ import annotations

import json
from collections import defaultdict

import numpy as np

from tests.baselines.report_helpers import TINY
from vistrack.baselines.figures import episode_gif
from vistrack.baselines.reports.tournament_report import write_report
from vistrack.baselines.tournament import recordings
from vistrack.baselines.tournament import tournament_config as tconfig
from vistrack.baselines.tournament.runner import KEEP_TELLING, map_env_kwargs, run_tournament
from vistrack.baselines.tournament.store import RESULTS, read_rows
from vistrack.baselines.tournament.telling import telling

RAW = {**TINY, "episodes": 5, "gifs": 1}


def _gifs(out):
    return {p.relative_to(out).as_posix(): p.read_bytes() for p in sorted((out / "gifs").rglob("*.gif"))}


def test_recorded_episodes_are_the_replays_and_draw_the_same_gifs(tmp_path):
    cfg = tconfig.from_dict(RAW)
    out = tmp_path / "run"
    run_tournament(cfg, out, progress=False)
    rows = read_rows(out / RESULTS)
    assert all(not any(k.startswith("_") for k in r) for r in rows)  # nothing private in results.jsonl
    groups = defaultdict(list)
    for r in rows:
        groups[(r["map"], r["pursuer"], r["evader"])].append(r)
    sources = cfg.sources()
    kept = 0
    for (m, p, e), rs in groups.items():
        spec = next(x for x in cfg.maps if x.label == m)
        env = map_env_kwargs(cfg, spec)
        lineup = spec.lineup(sources[("pursuer", p)], sources[("evader", e)])
        chosen = {int(r["seed"]) for r, _ in telling(rs, KEEP_TELLING)}
        for r in rs:
            got = recordings.load(out, cfg.hash, r)
            assert (got is not None) == (int(r["seed"]) in chosen), (m, p, e, r["seed"])
            if got is None:
                continue
            kept += 1
            rep = episode_gif.replay(r, env, lineup)
            assert rep.matches
            np.testing.assert_array_equal(got[0], rep.positions)
            np.testing.assert_array_equal(got[1], rep.seen)
            assert recordings.load(out, "another-hash", r) is None
            assert recordings.load(out, cfg.hash, {**r, "steps": r["steps"] + 1}) is None
    assert kept == len(groups) * KEEP_TELLING
    write_report(out, config=cfg, workers=1, matchup_gifs=3)
    drawn = _gifs(out)
    assert len(drawn) >= len(groups)
    recordings.clear(out)  # every GIF again, from replays this time
    for g in (out / "gifs").rglob("*.gif"):
        g.unlink()
    (out / "gifs" / "index.json").unlink()
    write_report(out, config=cfg, workers=1, matchup_gifs=3)
    assert _gifs(out) == drawn


def test_the_scalar_path_records_nothing_and_fresh_discards_recordings(tmp_path):
    cfg = tconfig.from_dict({**RAW, "episodes": 2})
    out = tmp_path / "run"
    run_tournament(cfg, out, progress=False, batch=False)
    assert not (out / recordings.FOLDER).exists()
    run_tournament(cfg, out, progress=False, fresh=True)
    assert any((out / recordings.FOLDER).iterdir())
    stale = out / recordings.FOLDER / "stale.npz"
    stale.write_bytes(b"x")
    run_tournament(cfg, out, progress=False, fresh=True)
    assert not stale.exists()
    json.loads((out / "config.json").read_text())
