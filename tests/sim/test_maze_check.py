"""The passage check: every built-in maze is passable, every BRIO correction is needed, and the
check finds (and names) gaps too narrow for the ball on small mazes built to have them."""

from __future__ import annotations

import json

import pytest

from labyrinth_core.cli.main import main
from labyrinth_core.sim.maze import Maze, builtin_maze_names, load_maze
from labyrinth_core.sim.maze_check import passage_blockages
from tools.brio_import import CORRECTIONS

BALL = 0.0127
T = 0.005  # wall thickness


def corridor(gap: float, field_h: float = 0.1) -> Maze:
    """A straight path along y = 0.05 through a wall across the field at x = 0.13 that has a
    `gap` (between the faces) centred on the path."""
    lo, hi = 0.05 - gap / 2 - T / 2, 0.05 + gap / 2 + T / 2
    walls = [{"a": [0.13, 0.0], "b": [0.13, lo]}, {"a": [0.13, hi], "b": [0.13, field_h]}]
    return probe(walls, [])


def probe(walls: list[dict], holes: list[dict], field: tuple[float, float] = (0.27, 0.1), y: float = 0.05) -> Maze:
    return Maze.model_validate(
        {
            "name": "probe",
            "field_size": list(field),
            "walls": walls,
            "holes": holes,
            "path": [[0.02, y], [0.25, y]],
            "start": [0.02, y],
            "goal": {"centre": [0.25, y]},
        }
    )


def hole_gap(room: float) -> Maze:
    """A hole just below the path (a wall from the bottom runs into it) and a wall from the top
    whose end leaves `room` for the ball centre between its face and the hole."""
    hole_y = 0.05 - 0.0075 - 0.001
    face = hole_y + 0.0075 + BALL / 2 + room
    walls = [{"a": [0.13, face + T / 2], "b": [0.13, 0.1]}, {"a": [0.13, 0.0], "b": [0.13, hole_y]}]
    return probe(walls, [{"centre": [0.13, hole_y]}])


def with_wall_end(maze: Maze, wall: int, end: str, point: tuple[float, float]) -> Maze:
    # A fresh model, not model_copy: that would carry over the cached wall arrays.
    data = maze.model_dump()
    data["walls"][wall][end] = point
    return Maze.model_validate(data)


@pytest.mark.parametrize("name", builtin_maze_names())
def test_every_builtin_maze_is_passable(name):
    assert passage_blockages(load_maze(name)) == []


def test_every_brio_correction_is_needed():
    """Put any one corrected wall end back where it was measured and the path is blocked there."""
    assert {f.layout for f in CORRECTIONS} == {"medium", "hard"}
    for fix in CORRECTIONS:
        maze = load_maze(f"brio-{fix.layout}")
        assert getattr(maze.walls[fix.wall], fix.end) == fix.point
        found = passage_blockages(with_wall_end(maze, fix.wall, fix.end, fix.was))
        assert len(found) == 1, (fix, found)
        pinch = found[0].pinches[0]
        assert f"walls[{fix.wall}]" in pinch.between, (fix, found)
        assert pinch.room < 0.001


def test_the_measured_hard_board_is_blocked_in_thirteen_places():
    maze = load_maze("brio-hard")
    for fix in CORRECTIONS:
        if fix.layout == "hard":
            maze = with_wall_end(maze, fix.wall, fix.end, fix.was)
    found = passage_blockages(maze)
    assert len(found) == 13
    arcs = [b.arc for b in found]
    assert arcs == sorted(arcs)
    assert all(0 < b.arc < maze.path_length for b in found)
    walls_36 = [b for b in found if {"walls[36]", "walls[14]"} == set(b.pinches[0].between)]
    assert len(walls_36) == 1 and walls_36[0].pinches[0].room == pytest.approx(0.0105 - BALL, abs=1e-6)
    assert walls_36[0].at == pytest.approx((0.185, 0.098), abs=0.001)


def test_a_gap_narrower_than_the_ball_blocks_and_a_wider_one_does_not():
    assert passage_blockages(corridor(0.014)) == []
    found = passage_blockages(corridor(0.012))
    assert len(found) == 1
    b = found[0]
    assert b.at == pytest.approx((0.13, 0.05), abs=0.001)
    assert b.arc == pytest.approx(0.11, abs=0.001)
    assert set(b.pinches[0].between) == {"walls[0]", "walls[1]"}
    assert b.pinches[0].room == pytest.approx(0.012 - BALL, abs=1e-6)
    assert "walls[1]" in b.describe() and "-0.7 mm" in b.describe()


def test_a_hole_beside_a_wall_end_blocks_when_the_ball_centre_has_no_room():
    # The ball falls when its centre is inside the hole, so between a wall and a hole the ball
    # centre needs its radius from the wall's face and the hole's radius from the hole's centre.
    found = passage_blockages(hole_gap(-0.0005))
    assert len(found) == 1
    assert found[0].pinches[0].between == ("walls[0]", "holes[0]")
    assert found[0].pinches[0].room == pytest.approx(-0.0005, abs=1e-6)
    assert passage_blockages(hole_gap(0.002)) == []


def test_a_detour_far_from_the_marked_path_does_not_count():
    # The wall closes the path's corridor; the field is tall, so the ball could go round above.
    maze = probe([{"a": [0.13, 0.0], "b": [0.13, 0.1]}], [], field=(0.27, 0.2), y=0.03)
    found = passage_blockages(maze)
    assert len(found) == 1 and found[0].obstacles == ["walls[0]"] and found[0].pinches == []
    assert passage_blockages(maze, corridor=0.2) == []


def test_a_short_cut_to_a_later_part_of_the_path_does_not_hide_a_blockage():
    # The path runs right along y 0.03, round the end of a wall along y 0.05 and back left to
    # the goal above the start. A wall across the lower corridor blocks it; the ball could
    # still reach the goal through the opening at the left end of the middle wall.
    maze = Maze.model_validate(
        {
            "name": "u-turn",
            "field_size": [0.27, 0.1],
            "walls": [{"a": [0.05, 0.05], "b": [0.22, 0.05]}, {"a": [0.13, 0.0], "b": [0.13, 0.05]}],
            "path": [[0.02, 0.03], [0.25, 0.03], [0.25, 0.07], [0.02, 0.07]],
            "start": [0.02, 0.03],
            "goal": {"centre": [0.02, 0.07]},
        }
    )
    found = passage_blockages(maze)
    assert len(found) == 1 and found[0].at == pytest.approx((0.13, 0.03), abs=0.002)
    assert "walls[1]" in found[0].obstacles
    opened = maze.model_dump()
    opened["walls"][1]["b"] = [0.13, 0.05 - T - 0.014]  # leaves a 14 mm gap below the middle wall
    assert passage_blockages(Maze.model_validate(opened)) == []


def test_margin_finds_the_tight_spots():
    maze = corridor(0.014)
    assert passage_blockages(maze, margin=0.0) == []
    assert len(passage_blockages(maze, margin=0.003)) == 1


def test_check_maze_command(capsys, tmp_path):
    assert main(["check-maze"]) == 0
    out = capsys.readouterr().out
    assert all(f"{name}: passable" in out for name in builtin_maze_names())
    blocked = tmp_path / "blocked.json"
    blocked.write_text(corridor(0.012).to_json())
    assert main(["check-maze", "brio-medium", str(blocked), "--json"]) == 1
    rows = json.loads(capsys.readouterr().out)
    assert [r["passable"] for r in rows] == [True, False]
    assert rows[1]["blockages"][0]["pinches"][0]["between"] == ["walls[0]", "walls[1]"]
    assert main(["check-maze", str(blocked)]) == 1
    assert "1 blockage(s)" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv, text",
    [
        (["check-maze", "no-such-maze"], "no maze 'no-such-maze'"),
        (["check-maze", "--margin", "-1"], "--margin must be"),
        (["check-maze", "--cell", "0"], "--cell must be"),
    ],
)
def test_check_maze_user_mistakes(capsys, argv, text):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and text in err
