"""Hostile maze files: any text gives one MazeError line naming the file and the field; the
load-time limits keep what the simulator allocates bounded, with room for the BRIO boards."""

from __future__ import annotations

import json
import math

import pytest

from labyrinth_core.errors import MazeError
from labyrinth_core.sim import maze as maze_module
from labyrinth_core.sim.maze import (
    GRID_CELL,
    MAX_GRID_ENTRIES,
    MAX_HOLES,
    MAX_PATH_POINTS,
    MAX_WALLS,
    builtin_maze_names,
    load_maze,
    maze_from_json,
)

from .bad_files import DEEP_JSON, LONG_NUMBER, json_with, make_fifo, one_line, returns_within


def base() -> dict:
    """brio-medium as plain JSON data, to spoil one field at a time."""
    return json.loads(load_maze("brio-medium").to_json())


def refused(text: str, *words: str) -> str:
    with pytest.raises(MazeError) as info:
        maze_from_json(text, "probe.json")
    msg = one_line(str(info.value))
    assert msg.startswith("probe.json"), msg
    for w in words:
        assert w in msg, msg
    return msg


# -- finding 3 ------------------------------------------------------------------------------------
def test_deep_nesting():
    refused(DEEP_JSON, "not valid JSON", "nested too deeply")
    refused('{"name": ' + DEEP_JSON + "}", "not valid JSON")


def test_a_5001_digit_number():
    refused(json_with(base(), ("format_version",), LONG_NUMBER), "a number is too long")


def test_odd_names_are_a_maze_error(tmp_path):
    for name in ("a\x00b.json", "x" * 5000 + ".json"):
        with pytest.raises(MazeError) as info:
            load_maze(name)
        one_line(str(info.value))


# -- finding 4 ------------------------------------------------------------------------------------
def test_a_fifo_maze_file(tmp_path):
    fifo = make_fifo(tmp_path / "maze.json")
    with pytest.raises(MazeError, match=r"is a FIFO \(named pipe\), not a maze file"):
        returns_within(10, lambda: load_maze(fifo), fifos=(fifo,))


def test_a_link_to_a_device(tmp_path):
    link = tmp_path / "maze.json"
    link.symlink_to("/dev/null")
    with pytest.raises(MazeError, match="is a character device, not a maze file"):
        load_maze(link)


def test_a_maze_file_over_the_limit(tmp_path):
    path = tmp_path / "big.json"
    path.write_text(json.dumps(base()) + " " * (1 << 20))
    with pytest.raises(MazeError, match="over the 1 MiB limit for a maze file"):
        load_maze(path)
    refused(json.dumps(base()) + " " * (1 << 20), "over the 1 MiB limit")


# -- finding 5 ------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "mutate, field",
    [
        (lambda d: d.update(field_size=[1e300, 0.2]), "field_size.0"),
        (lambda d: d.update(field_size=[0.3, 2.5]), "field_size.1"),
        (lambda d: d.update(ball_radius=1.0), "ball_radius"),
        (lambda d: d["holes"][0].update(radius=1.0), "holes.0.radius"),
        (lambda d: d["walls"][0].update(thickness=3.0), "walls.0.thickness"),
        (lambda d: d["goal"].update(radius=50.0), "goal.radius"),
    ],
)
def test_sizes_far_outside_a_board(mutate, field):
    data = base()
    mutate(data)
    refused(json.dumps(data), f"{field}: Input should be less than or equal to")


def _tiny_walls(n: int) -> list[dict]:
    """n short walls along the field's top edge."""
    return [
        {"a": [0.01 + 0.25 * k / n, 0.231], "b": [0.01 + 0.25 * k / n, 0.229], "thickness": 0.0001} for k in range(n)
    ]


def test_too_many_walls_holes_or_path_points():
    refused(
        json.dumps(base() | {"walls": _tiny_walls(MAX_WALLS + 1)}), f"walls: List should have at most {MAX_WALLS} items"
    )
    holes = [{"centre": [0.01 + 0.25 * k / (MAX_HOLES + 1), 0.23], "radius": 0.0001} for k in range(MAX_HOLES + 1)]
    refused(json.dumps(base() | {"holes": holes}), f"holes: List should have at most {MAX_HOLES} items")
    path = [[0.03 + 0.24 * k / MAX_PATH_POINTS, 0.2] for k in range(MAX_PATH_POINTS + 1)]
    refused(
        json.dumps(base() | {"path": path, "start": path[0]}), f"path: List should have at most {MAX_PATH_POINTS} items"
    )


def test_a_large_field_with_a_long_path_is_too_much_to_simulate():
    big = base() | {"field_size": [2.0, 2.0], "walls": [], "holes": []}
    big["path"] = [[0.03 if k % 2 == 0 else 1.9, 0.1 + 0.2 * k] for k in range(10)]
    big["start"] = big["path"][0]
    big["goal"] = {"centre": big["path"][-1], "radius": 0.012}
    refused(json.dumps(big), "field_size 2 x 2 m with 9 path segments is too much to simulate", "6,000,000")
    many_walls = base() | {"walls": _tiny_walls(400)}
    refused(json.dumps(many_walls), "walls (with the frame's 4) is too much to simulate")


def test_many_errors_are_summarised_in_one_line():
    data = base() | {"walls": [{"a": [5.0, 5.0], "b": [6.0, 6.0], "colour": "red"}] * 50}
    msg = refused(json.dumps(data))
    assert msg.endswith("more") and len(msg) < 2000


def test_the_builtin_boards_fit_the_limits_with_a_wide_margin():
    for name in builtin_maze_names():
        maze = load_maze(name)
        cells = math.ceil(maze.field_size[0] / GRID_CELL) * math.ceil(maze.field_size[1] / GRID_CELL)
        assert cells * (len(maze.path) - 1) * 4 < MAX_GRID_ENTRIES, name
        assert cells * (len(maze.walls) + 4) * 4 < MAX_GRID_ENTRIES, name
        assert len(maze.walls) * 10 < MAX_WALLS and len(maze.holes) * 10 < MAX_HOLES
        assert len(maze.path) * 10 < MAX_PATH_POINTS
        assert max(maze.field_size) * 5 < maze_module.MAX_FIELD_SIDE
        assert len(maze.to_json()) * 50 < maze_module.MAX_MAZE_FILE_BYTES
