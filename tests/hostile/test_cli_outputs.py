"""Outputs of the command line never land in the database or on a device, and every --png takes
only a format it can write (findings 6 and 9); --json is standard JSON (finding 7)."""

from __future__ import annotations

import json
import math
import shutil
import stat
from pathlib import Path

import numpy as np
import pytest

from labyrinth_core.cli.main import main
from labyrinth_core.cli.options import print_json
from labyrinth_core.demos.store import DemoStore, default_demos_dir

from .bad_files import make_char_device, make_fifo

GAME = "teacher-0-000"


@pytest.fixture
def db(tmp_path) -> Path:
    root = tmp_path / "demos"
    (root / "brio-medium").mkdir(parents=True)
    for gid in (GAME, "teacher-0-001"):
        shutil.copy(default_demos_dir() / "brio-medium" / f"{gid}.npz", root / "brio-medium")
    return root


def one_line_error(capsys, *argv: str) -> str:
    code = main(list(argv))
    out, err = capsys.readouterr()
    assert code == 2 and out == "", (code, out, err)
    assert err.count("\n") == 1 and err.startswith("labyrinth: error: ") and "Traceback" not in err, err
    return err.strip()


def files_under(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def test_no_output_flag_writes_into_the_database(capsys, db, tmp_path):
    before = files_under(db)
    game_file = db / "brio-medium" / "teacher-0-001.npz"
    d = str(db)
    cases = [
        ("--html", ["demos", "replay", GAME, "--demos-dir", d, "--html", str(game_file)]),  # replaced it, silently
        ("--html", ["demos", "replay", GAME, "--demos-dir", d, "--html", str(db / "replay.html")]),
        ("--png", ["demos", "show", GAME, "--demos-dir", d, "--png", str(db / "brio-medium" / "show.png")]),
        ("--png", ["segment", GAME, "--demos-dir", d, "--png", str(db / "figure3.png")]),
        (
            "--out",
            [
                "experiment",
                "observe",
                "--demos-dir",
                d,
                "--out",
                str(db / "results"),
                "--no-progress",
                "--demos",
                "1",
                "--trials",
                "1",
                "--test-games",
                "1",
            ],
        ),
    ]
    for flag, argv in cases:
        line = one_line_error(capsys, *argv)
        assert f"{flag} " in line and "inside the demonstration database" in line, line
    assert files_under(db) == before and not (db / "results").exists()
    assert DemoStore(db).scan().skipped == []


def test_commands_without_demos_dir_guard_the_shipped_database(capsys):
    shipped = default_demos_dir()
    targets = [shipped / "brio-medium" / "hostile-test-out.npz", shipped / "hostile-test-maze.png"]
    try:
        line = one_line_error(capsys, "play", "--max-seconds", "1", "--npz", str(targets[0]))
        assert "--npz " in line and "inside the demonstration database" in line
        line = one_line_error(capsys, "mazes", "show", "brio-easy", "--png", str(targets[1]))
        assert "--png " in line and "inside the demonstration database" in line
    finally:
        leftovers = [t for t in targets if t.exists()]
        for t in leftovers:
            t.unlink()
    assert leftovers == []


def test_an_output_onto_a_fifo_or_a_device_is_one_line_before_any_work(capsys, db, tmp_path):
    fifo = make_fifo(tmp_path / "page.html")
    line = one_line_error(capsys, "demos", "replay", GAME, "--demos-dir", str(db), "--html", str(fifo))
    assert line.endswith(f"--html {fifo} is a FIFO (named pipe), not a regular file: give a file name")
    assert stat.S_ISFIFO(fifo.lstat().st_mode)
    full = make_char_device(tmp_path / "full", 1, 7)  # like /dev/full (skips unless root)
    line = one_line_error(capsys, "demos", "replay", GAME, "--demos-dir", str(db), "--html", str(full))
    assert "--html " in line and "is a character device" in line
    assert stat.S_ISCHR(full.lstat().st_mode)


@pytest.mark.parametrize("command", [["demos", "show", GAME], ["segment", GAME], ["mazes", "show", "brio-medium"]])
def test_every_png_refuses_a_format_it_cannot_write(capsys, db, tmp_path, command):
    target = tmp_path / "x.npz"
    extra = [] if command[0] == "mazes" else ["--demos-dir", str(db)]
    line = one_line_error(capsys, *command, *extra, "--png", str(target))
    assert f"--png {target}: format 'npz' is not supported" in line and "png" in line.split("supported formats")[1]
    assert not target.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["demos"]


def test_a_failed_picture_write_names_its_flag(capsys, db, tmp_path):
    line = one_line_error(capsys, "demos", "show", GAME, "--demos-dir", str(db), "--png", str(tmp_path))
    assert line.startswith(f"labyrinth: error: cannot write --png {tmp_path}: ") and "Is a directory" in line


def test_print_json_writes_standard_json_only(capsys):
    print_json({"time": float("nan"), "max": np.float64("inf"), "n": np.int64(3), "path": Path("a/b")})
    text = capsys.readouterr().out
    data = json.loads(text, parse_constant=lambda name: pytest.fail(f"non-standard JSON {name}"))
    assert data == {"time": None, "max": None, "n": 3, "path": "a/b"} and not any(
        isinstance(v, float) and not math.isfinite(v) for v in data.values()
    )
