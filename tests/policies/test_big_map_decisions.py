"""Decisions on big (indexed) maps: the corner-game tables a run meets are solved cell by cell, give
the whole tables' answers, and are solved once per process, whatever the number of episodes, envs
and tournament tasks; the map's corners are found again by content."""

from __future__ import annotations

import numpy as np
import pytest

from vistrack.envs import spatial
from vistrack.envs.maps import load_map
from vistrack.envs.state import TrackingMap
from vistrack.envs.tracking import TrackingEnv
from vistrack.policies.corner import table
from vistrack.policies.corner.table import NODES, CornerTable
from vistrack.policies.map_corners import MapCorners
from vistrack.policies.prepare import prepare
from vistrack.policies.registry import make

MAP = {"map": "random", "map_seed": 1, "n_obstacles": 50}  # 303 vertices: indexed, 2 degree bins


def states(n: int) -> list:
    env = TrackingEnv(**MAP)
    out = []
    for k in range(n):
        env.reset(seed=300 + k)
        out.append(env.world_state())
    return out


def nodes_solved() -> int:
    return sum(st.nodes_solved for st in table._STACKS.values())


def test_corners_are_found_by_content_and_a_changed_map_is_built_anew():
    a = load_map("random", map_seed=1, n_obstacles=50)
    b = load_map("random", map_seed=1, n_obstacles=50)
    assert a is not b and MapCorners.of(a) is MapCorners.of(b)
    moved = list(b.obstacles)
    moved[3] = moved[3] + np.array([1e-9, 0.0])
    c = TrackingMap(b.name, tuple(moved), b.bounds, b.spawn, b.params)
    mc_c = MapCorners.of(c)
    assert mc_c is not MapCorners.of(a) and not np.array_equal(mc_c.vertices, MapCorners.of(a).vertices)
    with spatial.index_mode("brute"):
        d = load_map("random", map_seed=1, n_obstacles=50)
        brute = MapCorners.of(d)
    assert brute is not MapCorners.of(a) and not brute.indexed and MapCorners.of(a).indexed


def test_decisions_solve_the_cells_they_meet_once_with_the_whole_tables_answers():
    sts = states(6)
    table._STACKS.clear()
    prepare(sts[0].map)
    table._STACKS.clear()  # count only the decisions' nodes
    acts = {}
    for name, agent in (("field-time", "pursuer_0"), ("field-distance", "pursuer_0"), ("tangent", "evader_0")):
        pol = make(name, agent)
        acts[name] = [pol.act(None, s) for s in sts]
    (st,) = table._STACKS.values()
    met = np.unique(np.nonzero(st.solved)[0] // NODES)
    assert 0 < st.nodes_solved < 0.05 * NODES * len(met)  # cells, never whole tables
    for name, agent in (("field-time", "pursuer_0"), ("tangent", "evader_0")):  # again: nothing solved again
        solved = st.nodes_solved
        assert all(np.array_equal(make(name, agent).act(None, s), a) for s, a in zip(sts, acts[name], strict=True))
        assert st.nodes_solved == solved
    for g in met:  # the same stack with the whole tables of the bins met: the same actions, bit for bit
        sl = slice(g * NODES, (g + 1) * NODES)
        st.values[sl] = CornerTable.build(float(st.wedges[g]), st.ratio).values
        st.solved[sl] = True
    for name, agent in (("field-time", "pursuer_0"), ("field-distance", "pursuer_0"), ("tangent", "evader_0")):
        pol = make(name, agent)
        assert all(np.array_equal(pol.act(None, s), a) for s, a in zip(sts, acts[name], strict=True)), name


def test_the_tournament_cli_on_a_big_map_solves_each_cell_once_per_process(tmp_path, monkeypatch):
    """`vistrack tournament` with a random-map entry, in-process (workers = 1; a pool worker keeps
    its module state across tasks just the same): the map's corners are built once and no table
    node is solved again by a second run's episodes (other envs, other tasks, the same process)."""
    from vistrack.baselines.cli.main import main

    table._STACKS.clear()
    table._TABLES.clear()
    builds = []
    real = MapCorners._build.__func__

    def counted(cls, tracking_map):
        builds.append(tracking_map)
        return real(cls, tracking_map)

    monkeypatch.setattr(MapCorners, "_build", classmethod(counted))
    from vistrack.policies import map_corners

    monkeypatch.setattr(map_corners, "_BY_CONTENT", {})
    cfg = tmp_path / "big.toml"
    cfg.write_text('episodes = 3\ndt = 0.1\nmax_cycles = 40\nworkers = 1\ngifs = 0\n'
                   '[policies]\npursuers = ["field-time"]\nevaders = ["tangent"]\n'
                   '[[maps]]\nname = "random"\nmap_seed = 1\nn_obstacles = 50\n')
    args = ["tournament", str(cfg), "--no-progress", "--matchup-gifs", "0"]
    assert main([*args, "--out", str(tmp_path / "a")]) == 0
    first = nodes_solved()
    assert len(builds) == 1 and first > 0
    assert first < 0.05 * NODES * len(MapCorners.of(builds[0]).wedge_values)
    assert main([*args, "--out", str(tmp_path / "b"), "--no-batch"]) == 0  # the scalar path: new envs
    assert len(builds) == 1
    assert nodes_solved() == first or pytest.fail(f"{nodes_solved() - first} nodes solved again")
