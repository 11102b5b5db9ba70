"""The core CLI: `mazes`, `play`, `bench sim`, their --json contracts, and user mistakes."""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

import numpy as np
import pytest

from labyrinth_core.cli.main import build_parser, main
from labyrinth_core.demos.gamefile import load_game
from labyrinth_core.sim.maze import builtin_maze_names, load_maze


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def one_line_error(capsys, *argv: str) -> str:
    code, out, err = run(capsys, *argv)
    assert code == 2 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("labyrinth: error: "), err
    assert "Traceback" not in err
    return lines[0]


def test_mazes_list_json_contract(capsys):
    code, out, _ = run(capsys, "mazes", "list", "--json")
    rows = json.loads(out)
    assert code == 0 and [r["name"] for r in rows] == builtin_maze_names()
    for r in rows:
        assert {"name", "holes", "walls", "path_length_m"} <= set(r)
        maze = load_maze(r["name"])
        assert (r["holes"], r["walls"]) == (len(maze.holes), len(maze.walls))
        assert r["path_length_m"] == pytest.approx(maze.path_length, abs=1e-4)
    code, out, _ = run(capsys, "mazes", "list")
    assert code == 0 and all(name in out for name in builtin_maze_names())


def test_mazes_show_draws_a_png(capsys, tmp_path):
    png = tmp_path / "medium.png"
    code, out, _ = run(capsys, "mazes", "show", "brio-medium", "--png", str(png))
    assert code == 0 and "brio-medium" in out and str(png) in out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    code, out, _ = run(capsys, "mazes", "show", "brio-easy", "--json")
    assert json.loads(out)["name"] == "brio-easy"


def test_play_json_and_game_file(capsys, tmp_path):
    out_file = tmp_path / "game.npz"
    argv = ["play", "--maze", "brio-easy", "--policy", "random", "--seed", "3", "--max-seconds", "8", "--json"]
    code, out, err = run(capsys, *argv, "--npz", str(out_file))
    assert err == ""
    result = json.loads(out)
    assert code == 0
    assert {
        "maze",
        "policy",
        "seed",
        "completed",
        "time",
        "play_time",
        "penalties",
        "hole_falls",
        "resets",
        "steps",
    } <= set(result)
    assert result["maze"] == "brio-easy" and result["seed"] == 3 and result["time"] >= 8.0 - 1e-9
    assert result["penalties"] == result["hole_falls"] + result["resets"]
    game = load_game(out_file, load_maze("brio-easy"))
    assert game.steps == result["steps"]
    assert np.all(np.abs(game.tilt) <= 0.14)
    # The same seed plays the same game.
    code, again, _ = run(capsys, *argv)
    assert json.loads(again) == result
    code, text, _ = run(capsys, "play", "--maze", "brio-easy", "--max-seconds", "1")
    assert code == 0 and "gave up at the --max-seconds cap of 1 s" in text
    code, out, err = run(capsys, "play", "--maze", "brio-easy", "--max-seconds", "1", "--json")
    assert json.loads(out)["capped"] is True and json.loads(out)["max_seconds"] == 1.0
    # The old spelling of --npz still writes the file, with a note on stderr.
    old_file = tmp_path / "old.npz"
    code, _, err = run(capsys, "play", "--maze", "brio-easy", "--max-seconds", "1", "--out", str(old_file))
    assert code == 0 and old_file.is_file() and err == "labyrinth: warning: --out is deprecated, use --npz\n"


def test_bench_sim_json_contract(capsys):
    code, out, _ = run(capsys, "bench", "sim", "--json", "--rounds", "1", "--round-seconds", "0.02")
    figures = json.loads(out)
    assert code == 0
    for key in ("single_steps_per_s", "b30_board_steps_per_s", "b256_board_steps_per_s"):
        assert isinstance(figures[key], int) and figures[key] > 1000
    for key in ("b30", "b256"):
        ratio = figures[f"{key}_board_steps_per_s"] / figures["single_steps_per_s"]
        assert figures[f"{key}_ratio"] == pytest.approx(ratio, rel=1e-3)
    assert figures["b256_spaces"] > 1  # 256 balls never share one crowded space
    code, text, _ = run(capsys, "bench", "sim", "--rounds", "1", "--round-seconds", "0.02")
    assert code == 0 and "board-steps/s" in text


def test_bench_lwpr_prints_the_cross_figures(capsys, monkeypatch):
    from labyrinth_core.experiments import bench_lwpr

    figures = {
        "seed": 4,
        "cross_test_mse": 0.00291,
        "cross_rfs": 57,
        "train_s": 9.0,
        "updates_per_s": 2000.0,
        "update_us": 500.0,
        "predict_us": 13.0,
        "dot_us": 0.7,
        "predict_per_dot": 18.6,
        "update_per_dot": 714.0,
        "small6d_rfs": 8,
        "small6d_predict_us": 12.0,
        "small6d_predict_per_dot": 17.0,
    }
    seeds = []
    monkeypatch.setattr(bench_lwpr, "bench_lwpr", lambda seed: seeds.append(seed) or dict(figures, seed=seed))
    code, out, _ = run(capsys, "bench", "lwpr", "--seed", "4", "--json")
    assert code == 0 and json.loads(out)["cross_test_mse"] == 0.00291 and seeds == [4]
    code, text, _ = run(capsys, "bench", "lwpr")
    assert code == 0 and "test MSE 0.0029 with 57 receptive fields" in text and "per s" in text
    code, _, err = run(capsys, "bench", "lwpr", "--seed", "-1")
    assert code == 2 and "--seed must be 0 or more" in err


def _subcommands(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    (action,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return action.choices


def test_one_parser_tree_lists_every_command_in_a_fixed_order():
    commands = _subcommands(build_parser())
    assert list(commands) == [
        "mazes",
        "play",
        "eval",
        "bench",
        "demos",
        "teacher",
        "segment",
        "segment-stats",
        "check-maze",
        "experiment",
        "practice",
        "serve",
    ]
    assert list(_subcommands(commands["bench"])) == ["sim", "agent", "lwpr", "qlearn", "gym"]
    assert list(_subcommands(commands["experiment"])) == ["observe", "practice", "weights", "compare", "ablation"]
    assert list(_subcommands(commands["demos"])) == ["list", "show", "validate", "stats", "delete", "replay"]
    # Every parser built is the same tree: nothing is registered on the side.
    assert build_parser().format_help() == build_parser().format_help()


@pytest.mark.parametrize(
    "argv, words",
    [
        (["mazes", "show", "no-such-maze"], ["no-such-maze", "not a built-in"]),
        (["play", "--maze", "no-such-maze"], ["no-such-maze"]),
        (["play", "--policy", "wobble"], ["unknown policy", "wobble"]),
        (["play", "--policy", "constant:1,2"], ["out of range"]),
        (["play", "--policy", "constant:x"], ["two numbers"]),
        (["play", "--max-seconds", "-3"], ["--max-seconds"]),
        (["bench", "sim", "--rounds", "0"], ["--rounds"]),
        (["bench", "sim", "--round-seconds", "nan"], ["--round-seconds"]),
        (["bench", "sim", "--constant", "a,b"], ["--constant"]),
        (["bench", "sim", "--maze", "nowhere.json"], ["nowhere.json"]),
    ],
)
def test_user_mistakes_exit_2_with_one_line(capsys, argv, words):
    line = one_line_error(capsys, *argv)
    for w in words:
        assert w in line


def test_bad_maze_files_exit_2_with_one_line(capsys, tmp_path):
    broken = tmp_path / "broken.json"
    broken.write_text('{"name": "x",')
    assert "not valid JSON" in one_line_error(capsys, "mazes", "show", str(broken))
    outside = tmp_path / "outside.json"
    maze = json.loads(load_maze("brio-easy").to_json())
    maze["holes"][0]["centre"] = [5.0, 5.0]
    outside.write_text(json.dumps(maze))
    line = one_line_error(capsys, "play", "--maze", str(outside))
    assert "holes[0].centre" in line and "outside" in line
    assert "is a folder" in one_line_error(capsys, "play", "--maze", str(tmp_path))


def test_the_installed_command_reports_mistakes_without_a_traceback():
    out = subprocess.run(
        [sys.executable, "-m", "labyrinth_core.cli", "play", "--maze", "missing.json"], capture_output=True, text=True
    )
    assert out.returncode == 2 and out.stdout == ""
    assert out.stderr.strip().splitlines() == [out.stderr.strip()] and "missing.json" in out.stderr
    out = subprocess.run(
        [sys.executable, "-m", "labyrinth_core.cli", "play", "--seed", "x"], capture_output=True, text=True
    )
    assert out.returncode == 2 and "Traceback" not in out.stderr and "--seed" in out.stderr
