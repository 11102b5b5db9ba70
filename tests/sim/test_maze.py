"""Mazes as data: the built-ins load, files round-trip, and every bad input gets a clear error."""

from __future__ import annotations

import copy
import json
import math

import pytest

from labyrinth_core.errors import MazeError
from labyrinth_core.sim.maze import DEFAULT_MAZE, Maze, builtin_maze_names, load_maze, maze_from_json


def base() -> dict:
    """A small valid maze: one wall, one hole beside a straight path."""
    return {
        "name": "probe",
        "field_size": [0.3, 0.2],
        "walls": [{"a": [0.15, 0.0], "b": [0.15, 0.08], "thickness": 0.005}],
        "holes": [{"centre": [0.1, 0.15], "radius": 0.0075}],
        "path": [[0.03, 0.1], [0.27, 0.1]],
        "start": [0.03, 0.1],
        "goal": {"centre": [0.27, 0.1], "radius": 0.012},
    }


def rejected(data: dict | str) -> str:
    text = data if isinstance(data, str) else json.dumps(data)
    with pytest.raises(MazeError) as info:
        maze_from_json(text, "probe.json")
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith("probe.json")
    return msg


def test_builtins_load_and_default_is_brio_medium():
    names = builtin_maze_names()
    assert {"brio-easy", "brio-medium", "brio-hard"} <= set(names)
    assert DEFAULT_MAZE == "brio-medium"
    for name in names:
        maze = load_maze(name)
        assert maze.name == name
        assert maze.source, f"{name} records where it came from"
        assert len(maze.path) >= 2 and maze.path_length > 0.1
    medium = load_maze()
    assert len(medium.holes) > 0 and len(medium.walls) > 0
    assert math.isclose(medium.ball_radius * 2, 0.0127)


def test_base_probe_is_valid_and_round_trips_through_a_file(tmp_path):
    maze = Maze.model_validate(base())
    path = tmp_path / "probe.json"
    path.write_text(maze.to_json())
    again = load_maze(str(path))
    assert again == maze
    assert again.geometry_hash() == maze.geometry_hash()
    assert load_maze(path) == maze  # a Path works too


def test_builtin_round_trips_exactly(tmp_path):
    maze = load_maze("brio-hard")
    path = tmp_path / "hard.json"
    path.write_text(maze.to_json())
    assert load_maze(str(path)) == maze


@pytest.mark.parametrize(
    "mutate, field, reason",
    [
        (lambda d: d["walls"][0].update(b=[0.15, 0.5]), "walls[0].b", "outside"),
        (lambda d: d["walls"][0].update(a=[-0.1, 0.0]), "walls[0].a", "outside"),
        (lambda d: d["holes"][0].update(centre=[0.4, 0.15]), "holes[0].centre", "outside"),
        (lambda d: d.update(start=[0.1, 0.15]), "start", "inside holes[0]"),
        (lambda d: d["goal"].update(centre=[0.1, 0.152]), "goal.centre", "inside holes[0]"),
        (lambda d: d.update(start=[0.15, 0.04]), "start", "inside walls[0]"),
        (lambda d: d.update(start=[0.155, 0.04]), "start", "inside walls[0]"),  # the ball would overlap it
        (lambda d: d["goal"].update(centre=[0.151, 0.03]), "goal.centre", "inside walls[0]"),
        (lambda d: d.update(path=[[0.03, 0.1]]), "path", "at least two"),
        (lambda d: d.update(path=[]), "path", "at least two"),
        (lambda d: d.update(path=[[0.03, 0.1], [0.17, 0.19], [0.27, 0.1]]), "path segment 0", "crosses holes[0]"),
        (lambda d: d.update(start=[0.4, 0.1]), "start", "outside"),
        (lambda d: d.update(path=[[0.03, 0.1], [0.27, 0.3]]), "path[1]", "outside"),
    ],
)
def test_geometry_rejections_name_the_field(mutate, field, reason):
    data = copy.deepcopy(base())
    mutate(data)
    msg = rejected(data)
    assert field in msg and reason in msg, msg


@pytest.mark.parametrize("literal", ["NaN", "Infinity", "-Infinity"])
@pytest.mark.parametrize(
    "where, field",
    [
        (lambda d, v: d["walls"][0].update(thickness=v), "walls.0.thickness"),
        (lambda d, v: d["holes"][0].update(radius=v), "holes.0.radius"),
        (lambda d, v: d.update(start=[v, 0.1]), "start.0"),
        (lambda d, v: d["goal"].update(centre=[0.27, v]), "goal.centre.1"),
        (lambda d, v: d.update(field_size=[0.3, v]), "field_size.1"),
    ],
)
def test_non_finite_numbers_are_rejected(literal, where, field):
    data = copy.deepcopy(base())
    where(data, "__X__")
    text = json.dumps(data).replace('"__X__"', literal)
    msg = rejected(text)
    assert field in msg and "finite" in msg, msg


def test_unknown_fields_are_rejected_by_name():
    data = base() | {"colour": "blue"}
    msg = rejected(data)
    assert "colour" in msg and "unknown field" in msg
    data = copy.deepcopy(base())
    data["holes"][0]["depth"] = 1
    msg = rejected(data)
    assert "holes.0.depth" in msg and "unknown field" in msg


def test_missing_and_wrongly_typed_fields():
    data = base()
    del data["goal"]
    assert "goal" in rejected(data) and "required" in rejected(data).lower()
    assert "field_size" in rejected(base() | {"field_size": [0.3, -0.2]})
    assert "top level must be a JSON object" in rejected("[1, 2]")


def test_bad_json_says_where():
    msg = rejected('{"name": "x", ')
    assert "not valid JSON" in msg and "line 1" in msg


def test_missing_file_and_folder(tmp_path):
    with pytest.raises(MazeError, match="no maze .*nowhere.json.*not a built-in"):
        load_maze(str(tmp_path / "nowhere.json"))
    with pytest.raises(MazeError, match="is a folder"):
        load_maze(str(tmp_path))


def test_bad_file_names_the_file(tmp_path):
    path = tmp_path / "broken.json"
    path.write_text(json.dumps(base() | {"holes": [{"centre": [0.5, 0.5]}]}))
    with pytest.raises(MazeError, match=r"broken\.json is not a valid maze: .*holes\[0\]\.centre"):
        load_maze(str(path))
