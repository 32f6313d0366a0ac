"""Fuzz: any document as a JSON map file gives a playable map or one `InputError` line, nothing else.

Documents are random JSON values, map-shaped objects with random parts (huge integers, NaN,
nested lists, wrong types, polygons of random points), files of random bytes and deeply
nested ones; each is loaded as a file (`load_map`) and, when it loads, built into an env
(which checks that agents can play it).
"""

from __future__ import annotations

import json

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from vistrack.envs.errors import InputError
from vistrack.envs.maps import load_map
from vistrack.envs.tracking import TrackingEnv

scalars = st.one_of(st.none(), st.booleans(), st.integers(), st.integers(min_value=10**300, max_value=10**400),
                    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=8))
json_values = st.recursive(scalars, lambda inner: st.one_of(st.lists(inner, max_size=5),
                                                            st.dictionaries(st.text(max_size=6), inner, max_size=4)),
                           max_leaves=20)
coord = st.one_of(st.floats(-20, 20), st.integers(-20, 20), st.floats(allow_nan=True, allow_infinity=True),
                  st.text(max_size=2), st.none())
point = st.one_of(st.lists(coord, min_size=2, max_size=2), st.lists(coord, max_size=3), coord)


@st.composite
def rectangles(draw):
    x, y = draw(st.floats(-12, 12)), draw(st.floats(-12, 12))
    w, h = draw(st.floats(0.01, 25)), draw(st.floats(0.01, 25))
    return [[x, y], [x + w, y], [x + w, y + h], [x, y + h]]


sane_point = st.lists(st.floats(-12, 12), min_size=2, max_size=2)
polygon = st.one_of(rectangles(), rectangles(), st.lists(sane_point, min_size=3, max_size=6),
                    st.lists(point, max_size=7), json_values)
sane_box = st.tuples(st.floats(-12, 12), st.floats(-12, 12), st.floats(0.05, 20), st.floats(0.05, 20)).map(
    lambda b: [b[0], b[1], b[0] + b[2], b[1] + b[3]])
box = st.one_of(sane_box, sane_box, st.lists(st.floats(-15, 15), min_size=4, max_size=4), st.lists(coord, max_size=5),
                json_values)
map_docs = st.fixed_dictionaries(
    {"name": st.one_of(st.text(min_size=1, max_size=6), st.text(min_size=1, max_size=6), json_values),
     "obstacles": st.one_of(st.lists(polygon, max_size=4), st.lists(polygon, max_size=4), json_values)},
    optional={"bounds": st.one_of(st.none(), box, box),
              "spawn": st.one_of(st.dictionaries(st.sampled_from(["pursuer", "evader", "x"]), box, max_size=3),
                                 st.dictionaries(st.sampled_from(["pursuer", "evader"]), sane_box, max_size=2),
                                 json_values),
              "params": st.one_of(st.dictionaries(st.text(max_size=6), json_values, max_size=3), json_values)})
documents = st.one_of(
    map_docs.map(lambda d: json.dumps(d).encode()),
    map_docs.map(lambda d: json.dumps(d).encode()),
    map_docs.map(lambda d: json.dumps({**d, "extra": 1}).encode()),
    json_values.map(lambda d: json.dumps(d).encode()),
    st.binary(max_size=60),
    st.integers(1, 50_000).map(lambda n: b'{"name": "d", "obstacles": ' + b"[" * n + b"]" * n + b"}"),
)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(documents)
def test_a_map_file_loads_or_gives_one_input_error(tmp_path, data):
    path = tmp_path / "fuzz.json"
    path.write_bytes(data)
    try:
        tmap = load_map(path)
        TrackingEnv(map=tmap, n_rays=0).reset(seed=0)
    except InputError as exc:
        msg = str(exc)
        assert msg and "\n" not in msg and msg.startswith(("map file", "map '")), msg
