"""Fuzz: any TOML document as a tournament config gives a valid config or one `InputError` line.

Documents are built from the config's own vocabulary (every key of the schema, the game
fields, policy and map names, model and map files that exist, are broken or are folders)
mixed with junk keys and values of every TOML type, written with tomli-w; and raw bytes.
`tournament_config.load` must return a config or raise an `InputError` whose one line names
the file; nothing else. (Playing the configs is left to the CLI fuzz and the probes.)
"""

from __future__ import annotations

import datetime
import json

import pytest
import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from vistrack.baselines.tournament import tournament_config as tconfig
from vistrack.envs.errors import InputError
from vistrack.envs.params import GAME_FIELDS

toml_scalars = st.one_of(st.booleans(), st.integers(-3, 12), st.integers(), st.floats(allow_nan=True),
                         st.text(max_size=6), st.dates(), st.datetimes(timezones=st.just(datetime.UTC)))
toml_values = st.recursive(toml_scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.dictionaries(st.text(min_size=1, max_size=5), inner, max_size=3)),
    max_leaves=12)
POLICIES = ["greedy", "random", "corner", "tangent", "to-corner", "nobody", "ok.zip", "bad.zip", "dir.zip",
            "missing.zip"]
MAPS = ["corner", "pillars", "office", "random", "ok.json", "cover.json", "latin1.json", "dir.json",
        "missing.json", "nowhere"]
policy_item = st.one_of(st.sampled_from(POLICIES), st.fixed_dictionaries(
    {"name": st.sampled_from(POLICIES)}, optional={"maps": st.lists(st.sampled_from(MAPS), max_size=2)}),
    toml_values)
map_item = st.one_of(st.sampled_from(MAPS), st.fixed_dictionaries(
    {"name": st.sampled_from(MAPS)},
    optional={"label": st.text(max_size=4), "starts": st.sampled_from(["env", "finite", "x"]),
              "wedge_deg": st.one_of(st.floats(-10, 200), toml_values), "map_seed": toml_values,
              "n_obstacles": st.integers(-1, 9), "junk": toml_values}), toml_values)
top_keys = {
    "episodes": st.one_of(st.integers(-1, 4), toml_values), "seed": st.integers(-2, 5),
    "seeds": st.one_of(st.lists(st.integers(-1, 4), max_size=4), toml_values),
    "workers": st.one_of(st.integers(-1, 3), toml_values), "gifs": st.integers(-1, 3),
    "game": st.one_of(st.dictionaries(st.sampled_from([*GAME_FIELDS, "speed"]), toml_values, max_size=3),
                      toml_values),
    "policies": st.one_of(st.fixed_dictionaries({}, optional={
        "pursuers": st.one_of(st.lists(policy_item, max_size=3), toml_values),
        "evaders": st.one_of(st.lists(policy_item, max_size=3), toml_values),
        "learned": st.one_of(st.booleans(), toml_values)}), toml_values),
    "maps": st.one_of(st.lists(map_item, max_size=3), toml_values),
    **{k: st.one_of(st.floats(-1, 2), st.integers(-1, 700), toml_values) for k in GAME_FIELDS},
    "junk": toml_values,
}
BASE = {"episodes": 1, "dt": 0.1, "max_cycles": 20, "workers": 1, "gifs": 0,
        "policies": {"pursuers": ["greedy"], "evaders": ["random"]}, "maps": [{"name": "ok.json"}]}
"""A valid config; the mutated documents change up to three of its parts."""
PARTS = {**top_keys, "policies.pursuers": st.lists(policy_item, max_size=3),
         "policies.evaders": st.lists(policy_item, max_size=3), "policies.learned": toml_values,
         "maps.0": map_item, "maps.0.name": st.sampled_from(MAPS), "maps.1": map_item}


def put(node, path, value):
    """Set (value None: delete) the part at `path` (keys and list indices) where it can be reached."""
    for part in path[:-1]:
        if isinstance(node, list) and part.isdigit() and int(part) < len(node):
            node = node[int(part)]
        elif isinstance(node, dict):
            node = node.setdefault(part, {})
        else:
            return
    last = path[-1]
    if isinstance(node, list) and last.isdigit():
        i = min(int(last), len(node))
        node[i:i + 1] = [] if value is None else [value]
    elif isinstance(node, dict):
        if value is None:
            node.pop(last, None)
        else:
            node[last] = value


@st.composite
def mutated(draw):
    doc = json.loads(json.dumps(BASE))
    for _ in range(draw(st.integers(0, 3))):
        path = draw(st.sampled_from(sorted(PARTS)))
        put(doc, path.split("."), draw(st.one_of(PARTS[path], st.none())))
    return doc


documents = st.one_of(mutated(), mutated(), st.fixed_dictionaries({}, optional=top_keys))


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    """Files the documents name: a good and a bad model, maps good, unplayable and not UTF-8, folders."""
    from pathlib import Path

    base = tmp_path_factory.mktemp("fuzz-config")
    models = Path(__file__).resolve().parents[2] / "baselines" / "sb3" / "models"
    (base / "ok.zip").write_bytes((models / "ppo-evader-greedy.zip").read_bytes())
    (base / "ok.json").write_text(json.dumps({"name": "ok", "bounds": [0, 0, 10, 10], "obstacles": []}))
    (base / "bad.zip").write_bytes(b"not a model")
    for name in ("ok", "bad"):
        (base / f"{name}.json.sidecar").write_text("")  # not a sidecar: sidecars are NAME.json next to NAME.zip
    (base / "cover.json").write_text(json.dumps({"name": "c", "bounds": [0, 0, 1, 1],
                                                "obstacles": [[[-1, -1], [2, -1], [2, 2], [-1, 2]]]}))
    (base / "latin1.json").write_bytes('{"name": "caf\u00e9", "obstacles": []}'.encode("latin-1"))
    (base / "dir.zip").mkdir()
    (base / "dir.json").mkdir()
    return base


def check_load(path):
    try:
        cfg = tconfig.load(path)
    except InputError as exc:
        msg = str(exc)
        assert msg.startswith((f"{path}: ", f"config file {str(path)!r}")) and "\n" not in msg, msg
        return None
    assert cfg.maps and cfg.pursuers and cfg.evaders
    return cfg


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(documents)
def test_a_toml_config_loads_or_gives_one_input_error(folder, doc):
    path = folder / "fuzz.toml"
    try:
        text = tomli_w.dumps(doc)
    except (TypeError, ValueError):  # not representable in TOML (e.g. a NaN date): nothing to test
        return
    path.write_text(text, encoding="utf-8")
    check_load(path)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.one_of(st.binary(max_size=80), st.text(max_size=80).map(str.encode),
                 st.integers(1, 20_000).map(lambda n: b"x = " + b"[" * n + b"]" * n)))
def test_raw_bytes_as_a_config_give_one_input_error(folder, data):
    path = folder / "raw.toml"
    path.write_bytes(data)
    check_load(path)
