"""The corner-game tables solved node by node as queries meet them (`corner.table.TableStack`,
`GameTable`) against the whole tables built at once (`CornerTable.build`, the meshgrid form)."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest

from tests.policies.test_game_table import configs
from vistrack.policies.corner import table as table_mod
from vistrack.policies.corner import table_nodes
from vistrack.policies.corner.table import NODES, CornerTable, GameTable, TableStack

CASES = [(math.pi / 2, 0.8), (0.7, 1.2), (2.3, 0.5)]


def equal_answers(a: tuple[np.ndarray, ...], b: tuple[np.ndarray, ...]) -> bool:
    return all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))


@pytest.mark.parametrize("theta, ratio", CASES[:2], ids=["90deg-a0.8", "40deg-a1.2"])
def test_nodes_solved_in_any_order_and_company_are_the_built_table(theta, ratio):
    """Every node, solved in shuffled chunks that mix two tables of the stack (so each `solve_grid`
    call holds rows of two wedge angles), is the whole-table build's node bit for bit."""
    built = CornerTable.build(theta, ratio)
    other = 1.9
    st = TableStack((other, theta), ratio)
    rng = np.random.default_rng(3)
    nodes = rng.permutation(2 * NODES)
    for part in np.array_split(nodes, 9):
        st._solve(np.sort(part))
    assert st.complete and st.nodes_solved == 2 * NODES
    assert np.array_equal(st.values[NODES:], built.values)
    assert not np.array_equal(st.values[:NODES], built.values)  # the other table is another game


@pytest.mark.parametrize("theta, ratio", CASES, ids=[f"{math.degrees(t):.0f}deg-a{a}" for t, a in CASES])
def test_queries_equal_the_built_table_and_solve_only_the_cells_they_read(theta, ratio):
    p, e = configs(theta, 3000, seed=5)
    built = CornerTable.build(theta, ratio)
    lazy = GameTable(theta, ratio)
    first = [lazy.query(p[k:k + 30], e[k:k + 30], v_e=ratio) for k in range(0, 300, 30)]
    assert lazy.stack.nodes_solved <= 300 * 8  # only the cells read, never the whole table
    assert lazy.stack.nodes_solved > 0
    for k, got in zip(range(0, 300, 30), first, strict=True):
        assert equal_answers(got, built.query(p[k:k + 30], e[k:k + 30], v_e=ratio))
    for exact in (True, False):
        assert equal_answers(lazy.query(p, e, v_e=ratio, exact_unsure=exact),
                             built.query(p, e, v_e=ratio, exact_unsure=exact))
    assert np.array_equal(lazy.surely_wins(p, e), built.surely_wins(p, e))
    solved = lazy.stack.nodes_solved
    lazy.query(p, e, v_e=ratio)
    assert lazy.stack.nodes_solved == solved  # read again: nothing solved again
    done = lazy.stack.solved[:NODES]
    assert np.array_equal(lazy.stack.values[:NODES][done], built.values[done])
    assert not lazy.stack.values[:NODES][~done].any()  # untouched nodes stay unsolved zeros


def test_a_stack_of_several_wedges_answers_as_each_built_table():
    wedges = (0.5, 1.1, 2.0)
    ratio = 0.9
    st = TableStack(wedges, ratio)
    rng = np.random.default_rng(8)
    group = rng.integers(0, 3, 1500)
    p, e = np.empty((1500, 2)), np.empty((1500, 2))
    for g, th in enumerate(wedges):
        pg, eg = configs(th, 1500, seed=20 + g)
        p[group == g], e[group == g] = pg[group == g], eg[group == g]
    got = st.query(group, p, e, v_e=ratio)
    for g, th in enumerate(wedges):
        ref = CornerTable.build(th, ratio).query(p[group == g], e[group == g], v_e=ratio)
        assert equal_answers((got[0][group == g], got[1][group == g]), ref)


def test_tables_are_keyed_by_wedge_and_speed_ratio():
    """A changed speed ratio (or wedge) is another table: never the answers of one met before."""
    th = 1.2
    p, e = configs(th, 800, seed=9)
    a = table_mod.table(th, 0.8)
    a.query(p, e, v_e=0.8)
    b = table_mod.table(th, 0.9)
    assert b is not a and table_mod.table(th, 0.8) is a
    assert equal_answers(b.query(p, e, v_e=0.9), CornerTable.build(th, 0.9).query(p, e, v_e=0.9))
    assert table_mod.stack((th, 0.5), 0.8) is not table_mod.stack((th, 0.5), 0.9)
    assert table_mod.stack((th, 0.5), 0.8) is not table_mod.stack((th, 0.6), 0.8)


def test_a_node_the_solver_cannot_answer_copies_its_column_as_the_build_does(monkeypatch):
    """solve_grid raising for some nodes (a solver bug): the lazy table solves the whole u_e column of
    the failed node and fills it by the build's rule, so both give the same values and answers."""
    theta, ratio = 1.0, 0.8
    bad = {5000, 5000 + 7 * table_nodes.N_P * table_nodes.N_R, 40_000}
    bad_p, bad_e = table_nodes.node_points(np.full(len(bad), theta), np.array(sorted(bad)))
    bad_pe = np.concatenate([bad_p, bad_e], axis=1)
    real = table_nodes.solve_grid

    def failing(p, e, **kw):
        pe = np.concatenate([p, e], axis=1)
        if (pe[:, None] == bad_pe[None]).all(axis=-1).any():
            raise RuntimeError("no strategy (test)")
        return real(p, e, **kw)

    monkeypatch.setattr(table_nodes, "solve_grid", failing)
    built = CornerTable.build(theta, ratio)
    assert built.solver_failures == len(bad)
    lazy = GameTable(theta, ratio)
    st = lazy.stack
    cell = np.array([5000 - table_nodes.N_P * table_nodes.N_R, 40_000 - 1])  # cells holding the bad nodes
    st.fill(cell)
    assert st.solver_failures == len(bad)
    for n in bad:
        col = table_nodes.column_of(n)
        assert st.solved[col].all()
        assert np.array_equal(st.values[col], built.values[col])
    done = st.solved[:NODES]
    assert np.array_equal(st.values[:NODES][done], built.values[done])
    p, e = configs(theta, 2000, seed=4)
    assert equal_answers(lazy.query(p, e, v_e=ratio), built.query(p, e, v_e=ratio))


def _resident_bytes() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


@pytest.mark.skipif(not os.path.exists("/proc/self/statm"), reason="Linux /proc")
def test_memory_holds_the_nodes_met_not_whole_tables():
    """A 90-table stack holds 240 MB of address space; 90 nodes written one per table map a few
    kB each (numpy's own zeros ask for 2 MB huge pages there: ~180 MB, and ~0.1-0.8 s to clear)."""
    st = TableStack(tuple(np.linspace(0.1, 3.0, 90)), 0.8)
    before = _resident_bytes()
    nodes = np.arange(90) * NODES + 31_000
    st.values[nodes] = 1.0
    st.solved[nodes] = True
    assert _resident_bytes() - before < 8 * 2**20
    assert st.values[nodes].all() and st.values.sum() == 90 * 5
