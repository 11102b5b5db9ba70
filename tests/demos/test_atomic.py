"""The shared atomic writer: all or nothing under the final name."""

import pytest

from labyrinth_core.demos.atomic import atomic_output, atomic_write_text


def test_write_and_replace(tmp_path):
    target = tmp_path / "sub" / "f.txt"
    atomic_write_text(target, "one")
    atomic_write_text(target, "two")
    assert target.read_text() == "two"
    assert [p.name for p in target.parent.iterdir()] == ["f.txt"]


def test_no_overwrite_keeps_the_existing_file(tmp_path):
    target = tmp_path / "f.txt"
    atomic_write_text(target, "first")
    with pytest.raises(FileExistsError):
        atomic_write_text(target, "second", overwrite=False)
    assert target.read_text() == "first"
    assert [p.name for p in tmp_path.iterdir()] == ["f.txt"]


def test_a_failure_mid_write_leaves_nothing_and_keeps_the_old_file(tmp_path):
    target = tmp_path / "f.txt"
    atomic_write_text(target, "old")
    with pytest.raises(RuntimeError), atomic_output(target) as fh:
        fh.write(b"half a fi")
        raise RuntimeError("crash")
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["f.txt"]
