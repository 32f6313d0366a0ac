"""Tournament configs: the default job, validation errors that name the field, config hashes."""

from __future__ import annotations

import copy
import json

import pytest

from vistrack.baselines.cli import main
from vistrack.baselines.tournament import tournament_config as tconfig
from vistrack.baselines.tournament.runner import run_tournament
from vistrack.policies import registry

BASE = {
    "episodes": 2, "dt": 0.1, "max_cycles": 20, "workers": 1, "gifs": 0,
    "policies": {"pursuers": ["greedy"], "evaders": ["random"]},
    "maps": [{"name": "corner", "wedge_deg": 60}, "office"],
}


def with_(path: str, value):
    raw = copy.deepcopy(BASE)
    *head, last = path.split(".")
    d = raw
    for k in head:
        d = d[k]
    d[last] = value
    return raw


def test_default_config_is_the_main_job():
    cfg = tconfig.load()
    maps = {m.name for m in cfg.maps}
    assert maps == {"corner", "pillars", "office", "random"}
    pursuers = {p.name for p in cfg.pursuers}
    evaders = {e.name for e in cfg.evaders}
    assert {"corner", "field-time", "field-distance", "greedy"} <= pursuers
    assert {"tangent", "to-corner", "waypoints", "random"} <= evaders
    from vistrack.baselines.layouts import shipped_radii
    from vistrack.baselines.sb3.shipped import shipped_layouts

    layouts, radii = shipped_layouts(), shipped_radii()
    learned = {(e.role, e.name) for e in registry.entries() if e.kind == "learned"}
    one = {x for x in learned if layouts.get(x[1], (1, 1)) == (1, 1) and radii.get(x[1], 0.1) == 0.1}
    assert one <= {("pursuer", p) for p in pursuers} | {("evader", e) for e in evaders}
    # a team-trained model observes a team layout: no 1 x 1 map of the default fits it; a model
    # trained with point-like agents (radius 0.01) learned another game's clearances
    assert not (learned - one) & ({("pursuer", p) for p in pursuers} | {("evader", e) for e in evaders})
    assert ("evader", "ppo-evader-corner-point") in learned - one
    corner = next(m for m in cfg.maps if m.name == "corner")
    assert corner.params == {"wedge_deg": 90}


def test_overrides_and_seeds():
    cfg = tconfig.from_dict(BASE)
    assert cfg.seeds == (0, 1) and cfg.horizon == pytest.approx(2.0)
    assert tconfig.from_dict({**BASE, "episodes": 3, "seed": 10}).seeds == (10, 11, 12)
    assert tconfig.from_dict({k: v for k, v in BASE.items() if k != "episodes"} | {"seeds": [4, 2]}).seeds == (4, 2)
    assert tconfig.load(episodes=3).seeds == (0, 1, 2)


def test_hash_covers_outcomes_not_workers():
    h = tconfig.from_dict(BASE).hash
    assert tconfig.from_dict({**BASE, "workers": 2, "gifs": 3}).hash == h
    for change in ({"episodes": 3}, {"v_e": 0.9}, {"dt": 0.05}, {"max_cycles": 21},
                   {"maps": [{"name": "corner", "wedge_deg": 61}, "office"]}):
        assert tconfig.from_dict({**BASE, **change}).hash != h, change


@pytest.mark.parametrize(("raw", "match"), [
    (with_("policies.pursuers", ["greedy", "grredy"]),
     r"policies\.pursuers\[1\]: unknown pursuer policy 'grredy'; valid pursuer policies: .*corner.*greedy"),
    (with_("policies.evaders", ["tangent", "greedy"]),
     r"policies\.evaders\[1\]: unknown evader policy 'greedy'; valid evader policies: .*to-corner"),
    (with_("policies.evaders", ["missing.zip"]), r"policies\.evaders\[0\]: model file 'missing.zip' does not exist"),
    (with_("policies.evaders", []), r"'policies\.evaders' is empty"),
    (with_("policies.pursuers", [{"name": "greedy", "maps": ["attic"]}]),
     r"policies\.pursuers\[0\]\.maps: unknown map\(s\) \['attic'\]; maps of this config: \['corner', 'office'\]"),
    (with_("policies.pursuers", [{"name": "greedy", "map": ["corner"]}]),
     r"'policies\.pursuers\[0\]\.map' is not a field, got \['corner'\]; valid fields: maps, name"),
    (with_("policies.pursuers", [3]), r"'policies\.pursuers\[0\]' must be a table, got 3"),
    (with_("policies.learned", "yes"), r"'policies\.learned' must be true or false"),
    (with_("policies.teams", 2), r"'policies\.teams' is not a field, got 2; valid fields: evaders, learned, pursuers"),
    (with_("maps", [{"name": "attic"}]),
     r"maps\[0\]\.name: unknown map 'attic'; built-in maps: corner, office, pillars, random"),
    (with_("maps", ["nowhere.json"]), r"maps\[0\]\.name: map file 'nowhere.json' does not exist"),
    (with_("maps", [{"name": "corner", "wedge_deg": 200}]), r"maps\[0\] \('corner'\): wedge_deg must be"),
    (with_("maps", [{"name": "office", "wedge_deg": 90}]), r"maps\[0\] \('office'\): .*takes params"),
    (with_("maps", [{"name": "random", "map_seed": -1}]), r"maps\[0\] \('random'\): map_seed"),
    (with_("maps", ["corner", "corner"]), r"duplicate map labels \['corner'\]"),
    (with_("maps", [{"name": "corner", "starts": "hard"}]), r"'maps\[0\]\.starts' must be one of 'env' or 'finite'"),
    (with_("maps", [{"name": "office", "starts": "finite"}]), r"maps\[0\]\.starts: 'finite' .* needs a corner-game map"),
    (with_("maps", []), r"'maps' must have at least 1 item"),
    (with_("maps", [5]), r"'maps\[0\]' must be a table, got 5"),
    (with_("episodes", "3"), r"'episodes' must be an integer, got '3'"),
    (with_("episodes", 0), r"'episodes' must be >= 1"),
    (with_("v_e", -1.0), r"'v_e' must be >= 1e-06"),
    (with_("radius", 0), r"'radius' must be >= 1e-06"),
    ({**BASE, "game": {"v_x": 1.0}}, r"'v_x' is not a field"),
    (with_("dt", True), r"'dt' must be a finite number"),
    (with_("max_cycles", 2.5), r"'max_cycles' must be an integer"),
    ({**BASE, "seeds": [1, 1]}, r"'seeds' has duplicates"),
    ({**BASE, "seeds": [1, 2, 3]}, r"'episodes' \(2\) and 'seeds' \(3 seeds\) disagree"),
    ({**BASE, "episode": 3}, r"'episode' is not a field, got 3; valid fields: .*episodes"),
], ids=lambda x: "" if isinstance(x, dict) else x[:40])
def test_bad_config_names_the_field(raw, match):
    with pytest.raises(ValueError, match=match):
        tconfig.from_dict(raw)


def test_bad_toml_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("episodes = [\n")
    with pytest.raises(ValueError, match="is not valid TOML"):
        tconfig.load(bad)
    with pytest.raises(ValueError, match="does not exist"):
        tconfig.load(tmp_path / "none.toml")


def test_cli_bad_config_is_one_line_and_plays_nothing(tmp_path, capsys):
    cfg = tmp_path / "c.toml"
    cfg.write_text('[policies]\npursuers = ["greedy"]\nevaders = ["nobody"]\n[[maps]]\nname = "corner"\n')
    out = tmp_path / "out"
    assert main(["tournament", str(cfg), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"vistrack tournament: error: {cfg}: config field policies.evaders[0]: unknown evader policy")
    assert "\n" not in err and not out.exists()


def test_policy_that_cannot_play_a_map_fails_before_any_episode(tmp_path):
    class CornerOnly:
        def __init__(self, agent):
            self.agent = agent

        def reset(self, seed=None):
            pass

        def act(self, obs, state):
            if "wedge_angle" not in state.map.params:
                raise ValueError("needs the corner map")
            return obs[:2] * 0

    registry.register("test-corner-only", "pursuer", CornerOnly, "test only")
    try:
        cfg = tconfig.from_dict(with_("policies.pursuers", ["greedy", "test-corner-only"]))
        with pytest.raises(ValueError, match=r"pursuer policy 'test-corner-only' cannot play map 'office': "
                                             r"needs the corner map \(restrict it"):
            run_tournament(cfg, tmp_path / "out", progress=False)
        assert not (tmp_path / "out").exists()
        ok = with_("policies.pursuers", ["greedy", {"name": "test-corner-only", "maps": ["corner"]}])
        summary = run_tournament(tconfig.from_dict(ok), tmp_path / "out", progress=False)
        assert summary.played == 3 * 2
    finally:
        registry._REGISTRY.pop(("pursuer", "test-corner-only"))


def test_results_of_another_config_are_refused(tmp_path):
    run_tournament(tconfig.from_dict(BASE), tmp_path, progress=False)
    before = (tmp_path / "results.jsonl").read_bytes()
    with pytest.raises(ValueError, match=r"not of this config .*differing config fields: .*max_cycles"):
        run_tournament(tconfig.from_dict({**BASE, "max_cycles": 30}), tmp_path, progress=False)
    assert (tmp_path / "results.jsonl").read_bytes() == before


def test_hash_covers_the_code_and_learned_models():
    from vistrack.policies.scripted import RandomPolicy

    code = dict(tconfig.from_dict(BASE).identity()["code"])
    assert set(code) == {"envs", "policies"} and all(len(v) == 16 for v in code.values())
    registry.register("test-learned", "evader", RandomPolicy, "test only", kind="learned")
    try:
        cfg = tconfig.from_dict(with_("policies.evaders", ["random", "test-learned"]))
        assert set(cfg.identity()["code"]) == {"envs", "policies", "baselines"}
        learned = tconfig.from_dict({**BASE, "policies": {**BASE["policies"], "learned": True}})
        from vistrack.baselines.layouts import shipped_radii
        from vistrack.baselines.sb3.shipped import shipped_layouts

        # the maps here are 1 x 1 and the discs 0.1 m: team-trained and point-agent models are left out
        layouts, radii = shipped_layouts(), shipped_radii()
        shipped = [e.name for e in registry.entries("evader") if e.kind == "learned"
                   and layouts.get(e.name, (1, 1)) == (1, 1) and radii.get(e.name, 0.1) == 0.1]
        assert "test-learned" in shipped
        assert [e.name for e in learned.evaders] == ["random", *shipped]
    finally:
        registry._REGISTRY.pop(("evader", "test-learned"))


def test_cli_fresh_discards_results_of_another_config(tmp_path, capsys):
    cfg = tmp_path / "c.toml"
    text = ('episodes = 1\nmax_cycles = 10\nworkers = 1\ngifs = 0\n[policies]\npursuers = ["greedy"]\n'
            'evaders = ["random"]\n[[maps]]\nname = "office"\n')
    cfg.write_text(text)
    out = str(tmp_path / "out")
    assert main(["tournament", str(cfg), "--out", out, "--no-progress"]) == 0
    cfg.write_text(text.replace("max_cycles = 10", "max_cycles = 12"))
    capsys.readouterr()
    assert main(["tournament", str(cfg), "--out", out, "--no-progress"]) == 2
    assert "differing config fields: max_cycles" in capsys.readouterr().err
    assert main(["tournament", str(cfg), "--out", out, "--no-progress", "--fresh"]) == 0
    assert json.loads((tmp_path / "out" / "config.json").read_text())["config"]["max_cycles"] == 12
    assert len((tmp_path / "out" / "results.jsonl").read_text().splitlines()) == 1


def test_model_paths_resolve_against_the_config_folder(tmp_path, monkeypatch):
    (tmp_path / "models").mkdir()
    model = tmp_path / "models" / "m.zip"
    model.write_bytes(b"weights v1")
    cfg_file = tmp_path / "c.toml"
    cfg_file.write_text('[policies]\npursuers = ["greedy"]\nevaders = ["random", "models/m.zip"]\n'
                        '[[maps]]\nname = "office"\n')
    monkeypatch.chdir(tmp_path / "models")  # not the config's folder
    cfg = tconfig.load(cfg_file)
    spec = cfg.evaders[1]
    assert spec.name == "models/m.zip" and spec.path == str(model.resolve()) and spec.source == spec.path
    assert cfg.sources()[("evader", "models/m.zip")] == str(model.resolve())
    model.write_bytes(b"weights v2")  # retrained: another config
    assert tconfig.load(cfg_file).hash != cfg.hash


def test_json_map_files(tmp_path, monkeypatch):
    from vistrack.envs.maps import load_map, save_map

    (tmp_path / "maps").mkdir()
    save_map(load_map("office"), tmp_path / "maps" / "floor.json")
    cfg_file = tmp_path / "c.toml"
    cfg_file.write_text('episodes = 1\nmax_cycles = 10\nworkers = 1\ngifs = 0\n[policies]\n'
                        'pursuers = [{name = "greedy", maps = ["floor"]}]\nevaders = ["random"]\n'
                        '[[maps]]\nname = "maps/floor.json"\n')
    monkeypatch.chdir(tmp_path / "maps")
    cfg = tconfig.load(cfg_file)
    (m,) = cfg.maps
    assert (m.label, m.name, m.path) == ("floor", "maps/floor.json", str((tmp_path / "maps" / "floor.json").resolve()))
    run_tournament(cfg, tmp_path / "out", progress=False)
    assert json.loads((tmp_path / "out" / "results.jsonl").read_text())["map"] == "floor"
    tmap = load_map("office")
    save_map(type(tmap)(tmap.name, tmap.obstacles[:-1], tmap.bounds), tmp_path / "maps" / "floor.json")
    assert tconfig.load(cfg_file).hash != cfg.hash  # another map: another config


@pytest.mark.parametrize("meta, said, unsaid", [
    ({"dt": 0.05, "env_kwargs": {"v_e": 0.8}}, "dt 0.05 (here 0.1)", "v_e"),  # same speed: not named
    ({"env_kwargs": {"radius": 0.01, "dt": 0.1}}, "radius 0.01 (here 0.1)", "dt"),  # same dt as BASE's
], ids=["dt", "radius"])
def test_learned_policy_trained_in_another_game_is_warned_about(meta, said, unsaid, tmp_path, capsys):
    from vistrack.policies.scripted import RandomPolicy

    class Trained(RandomPolicy):
        @property
        def meta(self):
            return meta

    registry.register("test-trained", "evader", Trained, "test only", kind="learned")
    try:
        run_tournament(tconfig.from_dict(with_("policies.evaders", ["test-trained"])), tmp_path, progress=False)
    finally:
        registry._REGISTRY.pop(("evader", "test-trained"))
    err = capsys.readouterr().err
    assert f"warning: learned policy 'test-trained' was trained at {said}" in err
    assert unsaid not in err.split("test-trained' was trained at")[-1]


def test_a_misspelt_key_is_named_before_the_key_it_hides(tmp_path):
    """`episdes` and no `maps`: the unknown key is the error shown, not 'maps is required'."""
    with pytest.raises(ValueError, match=r"config field 'episdes' is not a field, got 3"):
        tconfig.from_dict({"episdes": 3})


def test_learned_true_plays_a_team_trained_model_only_on_its_team_setting():
    from vistrack.baselines.sb3.shipped import shipped_layouts

    team = [name for name, layout in shipped_layouts().items() if layout == (2, 1)]
    assert team, "no shipped 2 x 1 model"
    cfg = tconfig.from_dict({**BASE, "maps": ["pillars", {"name": "pillars", "n_pursuers": 2},
                                              {"name": "office", "n_pursuers": 3, "n_evaders": 2}],
                             "policies": {**BASE["policies"], "learned": True}})
    got = {e.name: e.maps for e in cfg.evaders}
    labels = [m.label for m in cfg.maps]
    for name in team:
        assert got[name] == (labels[1],)                    # pillars-2x1 only
    one = [n for n, layout in shipped_layouts().items() if layout == (1, 1) and n in got]
    assert one and all(got[n] == (labels[0],) for n in one)  # the 1 x 1 models: the 1 x 1 map only


def test_learned_true_plays_a_model_only_at_the_radius_it_trained_at():
    """`ppo-evader-corner-point` trained with 0.01 m discs: it joins a 0.01 m tournament, the
    0.1 m models do not, and back; named in the line-up it plays anyway (with a warning)."""
    from vistrack.baselines.layouts import shipped_radii

    radii = shipped_radii()
    assert radii["ppo-evader-corner-point"] == pytest.approx(0.01) and radii["ppo-evader-corner"] == pytest.approx(0.1)
    raw = {"maps": ["corner"], "episodes": 2, "policies": {"pursuers": ["corner"], "evaders": ["tangent"],
                                                            "learned": True}}
    point = {e.name for e in tconfig.from_dict({**raw, "radius": 0.01}).evaders}
    disc = {e.name for e in tconfig.from_dict(raw).evaders}
    assert "ppo-evader-corner-point" in point and "ppo-evader-corner" not in point
    assert "ppo-evader-corner" in disc and "ppo-evader-corner-point" not in disc
    named = tconfig.from_dict({**raw, "policies": {**raw["policies"], "evaders": ["ppo-evader-corner-point"]}})
    assert [e.name for e in named.evaders].count("ppo-evader-corner-point") == 1
