"""User mistakes found by sweeping the CLI: each exits 2 with one line, never a traceback."""

from __future__ import annotations

import argparse

import pytest

from app.config import config_from_args
from labyrinth_core.errors import LabyrinthError
from tests.cli.test_core import one_line_error


def test_play_rejects_an_infinite_max_seconds(capsys):
    assert "--max-seconds" in one_line_error(capsys, "play", "--max-seconds", "inf")


@pytest.mark.parametrize("argv", [["play", "--policy", "random"], ["bench", "sim", "--rounds", "1"]])
def test_a_negative_seed_is_one_line_not_a_numpy_traceback(capsys, argv):
    assert "--seed must be 0 or more" in one_line_error(capsys, *argv, "--seed", "-1")


def test_mazes_show_reports_an_unwritable_png_in_one_line(capsys, tmp_path):
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    for target, words in [
        (tmp_path, "Is a directory"),  # a folder, not a file name
        (a_file / "maze.png", "a folder on the path is a file"),
        (tmp_path / "maze.nosuchformat", "not supported"),
    ]:
        line = one_line_error(capsys, "mazes", "show", "brio-easy", "--png", str(target))
        assert words in line, line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file"]  # no temporary file left behind


def _serve_args(tmp_path, **overrides) -> argparse.Namespace:
    args = {
        "host": "127.0.0.1",
        "port": 0,
        "maze": "brio-easy",
        "demos_dir": tmp_path / "demos",
        "mazes_dir": None,
        "replays_dir": None,
    }
    return argparse.Namespace(**{**args, **overrides})


@pytest.mark.parametrize("host", ["999.1.1.1", "no-such-host.invalid", "192.0.2.1"])
def test_serve_refuses_a_host_that_is_not_ours_instead_of_hanging(tmp_path, host):
    # viser retries the next port on any bind error, so a foreign host used to hang forever
    with pytest.raises(LabyrinthError, match="cannot listen on --host"):
        config_from_args(_serve_args(tmp_path, host=host))


def test_serve_accepts_local_hosts_and_rejects_a_replays_dir_that_is_a_file(tmp_path):
    for host in ("127.0.0.1", "0.0.0.0", "localhost"):
        assert config_from_args(_serve_args(tmp_path, host=host)).host == host
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    with pytest.raises(LabyrinthError, match="--replays-dir .* is a file"):
        config_from_args(_serve_args(tmp_path, replays_dir=a_file))


def test_a_game_file_under_a_file_is_not_reported_as_already_existing(capsys, tmp_path):
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    line = one_line_error(capsys, "play", "--max-seconds", "1", "--npz", str(a_file / "game.npz"))
    assert "cannot write" in line and "a folder on the path is a file" in line and "already exists" not in line


def test_demos_list_of_a_missing_database_is_an_error_not_an_empty_list(capsys, tmp_path):
    line = one_line_error(capsys, "demos", "list", "--demos-dir", str(tmp_path / "mistyped"))
    assert "no demonstration database" in line and "mistyped" in line
