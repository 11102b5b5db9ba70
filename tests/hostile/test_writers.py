"""Writers never replace what they must not, and never write non-standard JSON."""

from __future__ import annotations

import json
import math
import stat
from pathlib import Path

import numpy as np
import pytest

from labyrinth_core.demos.atomic import atomic_write_bytes, atomic_write_text
from labyrinth_core.demos.gamefile import save_game
from labyrinth_core.errors import GameFileError
from labyrinth_core.sim.maze import load_maze
from labyrinth_core.strict_json import dumps_json, parse_json

from .bad_files import DEEP_JSON, LONG_NUMBER, make_char_device, make_fifo, one_line


def _strict_loads(text: str):
    def refuse(name: str):
        raise AssertionError(f"non-standard JSON constant {name}")

    return json.loads(text, parse_constant=refuse)


# -- finding 6: the atomic writer ---------------------------------------------------------------
def test_a_device_is_not_replaced_by_a_file(tmp_path):
    full = make_char_device(tmp_path / "full", 1, 7)  # like /dev/full
    with pytest.raises(OSError) as info:
        atomic_write_text(full, "<html>")
    assert "is a character device, not a regular file" in one_line(info.value.strerror)
    assert stat.S_ISCHR(full.lstat().st_mode)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["full"]  # no temporary file made beside it


def test_a_link_to_a_device_is_refused(tmp_path):
    link = tmp_path / "out.html"
    link.symlink_to("/dev/null")
    with pytest.raises(OSError, match="character device"):
        atomic_write_bytes(link, b"x")
    assert link.is_symlink()


def test_a_fifo_is_not_replaced(tmp_path):
    fifo = make_fifo(tmp_path / "pipe.png")
    with pytest.raises(OSError) as info:
        atomic_write_bytes(fifo, b"png")
    assert "FIFO" in info.value.strerror
    assert stat.S_ISFIFO(fifo.lstat().st_mode)


def test_a_folder_is_not_replaced(tmp_path):
    folder = tmp_path / "out"
    folder.mkdir()
    with pytest.raises(IsADirectoryError):
        atomic_write_text(folder, "x")
    assert folder.is_dir() and list(folder.iterdir()) == []
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_save_game_onto_a_fifo_is_one_line(tmp_path, game, meta):
    fifo = make_fifo(tmp_path / "g.npz")
    with pytest.raises(GameFileError, match=r"cannot write .*g.npz: it is a FIFO \(named pipe\), not a regular file"):
        save_game(fifo, game, meta)


def test_regular_files_are_still_replaced(tmp_path):
    target = tmp_path / "page.html"
    target.write_text("old")
    atomic_write_text(target, "new")
    assert target.read_text() == "new"


# -- finding 7: standard JSON only ---------------------------------------------------------------
def test_dumps_json_writes_only_standard_json():
    data = {
        "nan": float("nan"),
        "inf": float("inf"),
        "neg": -math.inf,
        "ok": 1.5,
        "np": np.float64("nan"),
        "arr": np.array([1.0, np.inf]),
        "int": np.int64(3),
        "path": Path("/x"),
        "nested": [{"t": (float("nan"), 2)}],
        4: "key as json writes it",
    }
    text = dumps_json(data, sort_keys=False)
    assert _strict_loads(text) == {
        "nan": None,
        "inf": None,
        "neg": None,
        "ok": 1.5,
        "np": None,
        "arr": [1.0, None],
        "int": 3,
        "path": "/x",
        "nested": [{"t": [None, 2]}],
        "4": "key as json writes it",
    }
    assert dumps_json({"a": object()}, default=lambda o: "obj") == '{"a": "obj"}'
    with pytest.raises(TypeError):
        dumps_json({"a": object()})
    assert dumps_json({"b": 1, "a": [1, 2]}, indent=1, sort_keys=True) == json.dumps(
        {"b": 1, "a": [1, 2]}, indent=1, sort_keys=True
    )


@pytest.mark.parametrize(
    "text, reason",
    [
        (DEEP_JSON, "nested too deeply"),
        ("[" + LONG_NUMBER + "]", "a number is too long"),
        ('{"a": }', "Expecting value at line 1 column 7"),
        (b"\xff\xfe", "not UTF-8 text"),
    ],
)
def test_parse_json_fails_with_one_line(text, reason):
    with pytest.raises(ValueError) as info:
        parse_json(text)
    assert reason in one_line(str(info.value))


def test_the_library_json_writers_emit_no_nan(meta):
    maze_text = load_maze("brio-hard").to_json()
    _strict_loads(maze_text)
    _strict_loads(meta.model_dump_json())
