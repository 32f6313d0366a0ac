"""Atomic writes (vistrack.envs.atomic): whole files only, and two writers of one file never
collide on a temporary file (the cause of a tournament run's rare exit 1 when two processes
wrote one folder's report at once: both used ``report.html.tmp``)."""

from __future__ import annotations

import pytest

from vistrack.envs.atomic import atomic_path, atomic_write_text


def test_two_interleaved_writers_of_one_file_both_succeed_and_the_last_wins(tmp_path):
    target = tmp_path / "report.html"
    with atomic_path(target) as first, atomic_path(target) as second:
        assert first != second and first.parent == second.parent == tmp_path
        first.write_text("first")
        second.write_text("second")
    # the inner block (second) ends first, then the outer one replaces it
    assert target.read_text() == "first"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report.html"]


def test_an_error_keeps_the_old_file_and_leaves_no_temporary_file(tmp_path):
    target = atomic_write_text(tmp_path / "sub" / "index.json", "old")
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError("writer died")
    assert target.read_text() == "old"
    assert [p.name for p in target.parent.iterdir()] == ["index.json"]


def test_the_temporary_file_keeps_the_suffix_writers_choose_a_format_by(tmp_path):
    import numpy as np

    target = tmp_path / "rec.npz"
    with atomic_path(target) as tmp:
        assert tmp.suffix == ".npz"
        np.savez_compressed(tmp, a=np.arange(3))
    assert np.load(target)["a"].tolist() == [0, 1, 2]
    assert (target.stat().st_mode & 0o777) == 0o644
