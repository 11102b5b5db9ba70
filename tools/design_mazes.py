"""The two boards designed here (issue 11), as code: `python -m tools.design_mazes`.

Both keep the BRIO boards' physical scale (a 0.276 x 0.231 m field, a 12.7 mm ball, 15 mm holes,
5 mm walls) and differ from them in character, so that the practice learner is measured on boards
no one tuned it on:

- `spiral`: one long corridor winding inwards, twice round, to a dead end in the middle. Nine
  corners; at each turn a hole sits on the inside, where a ball that cuts the corner would roll.
  The marked path keeps to the outside of every turn, into the corner.
- `slalom`: an open field with almost no walls. Seven columns of holes cross it, each open at one
  end (alternately at the bottom and the top) and closed at the other by a short wall, and the
  marked path weaves through the gaps, down and up the hole-lined lanes between the columns:
  guiding the ball, hardly ever rolling on a wall.

The generator is deterministic; it writes labyrinth_core/sim/mazes/spiral.json and slalom.json
(the files are committed; tests/sim/test_design_mazes.py checks that they are what this writes).
"""

from __future__ import annotations

import argparse
import math
from itertools import pairwise
from pathlib import Path

from labyrinth_core.demos.atomic import atomic_write_text
from labyrinth_core.sim.maze import (
    DEFAULT_BALL_RADIUS,
    DEFAULT_HOLE_RADIUS,
    DEFAULT_WALL_THICKNESS,
    GoalRegion,
    Hole,
    Maze,
    Wall,
)

FIELD = (0.276, 0.231)  # m: the BRIO boards' playing field
SOURCE = "designed for labyrinth, issue 11 (tools/design_mazes.py)"
HALF_WALL = DEFAULT_WALL_THICKNESS / 2
Point = tuple[float, float]


def _mm(value: float) -> float:
    """Coordinates rounded to 0.1 mm: the files stay readable and the design exact."""
    return round(value, 4)


def _pt(x: float, y: float) -> Point:
    return (_mm(x), _mm(y))


# ----------------------------------------------------------------------------- spiral

SPIRAL_PITCH = 0.040  # m between neighbouring turns of the spiral wall: a 35 mm corridor
SPIRAL_PATH_INSET = 0.012  # m from the corridor's outer face to the marked path (the ball rides there)
SPIRAL_HOLE_GAP = 0.0015  # m between a turn's hole and each of the two wall faces it sits against
SPIRAL_TURNS = 9  # two rings of four, then one into the middle: the last leg runs up a right side


def _spiral_corners(level: list[float], count: int) -> list[Point]:
    """The first `count` corners of an anticlockwise rectangular spiral whose ring i runs
    `level[i]` in from the field's edges: right along the bottom, up the right, left along the
    top, down the left and in to the next ring's bottom."""
    width, height = FIELD
    corners: list[Point] = []
    for d, d_next in pairwise(level):
        corners += [(width - d, d), (width - d, height - d), (d, height - d), (d, d_next)]
    return corners[:count]


def spiral() -> Maze:
    height = FIELD[1]
    levels = range(SPIRAL_TURNS // 4 + 2)
    # The spiral wall's centre line on ring i lies (i + 1) pitches in; the path keeps SPIRAL_PATH_INSET
    # off the outer face of ring i's corridor (the frame on ring 0, the previous ring's wall inside).
    wall_level = [(i + 1) * SPIRAL_PITCH for i in levels]
    path_level = [i * SPIRAL_PITCH + (HALF_WALL if i else 0.0) + SPIRAL_PATH_INSET for i in levels]
    turns = _spiral_corners(path_level, SPIRAL_TURNS)
    # The wall starts at the left frame above the start and bends once at each turn (on its inside);
    # its last piece closes the innermost corridor against the ring outside it: a dead end.
    bends = _spiral_corners(wall_level, SPIRAL_TURNS)
    inner = SPIRAL_TURNS // 4  # the ring the last leg runs in, up its right side
    wall_points = [(0.0, wall_level[0]), *bends, (bends[-1][0], height - wall_level[inner - 1])]
    walls = [Wall(a=_pt(*a), b=_pt(*b)) for a, b in pairwise(wall_points)]
    # Each turn's hole sits in the angle of the wall's bend, SPIRAL_HOLE_GAP off both faces: where a
    # ball cutting the corner rolls.
    reach = HALF_WALL + SPIRAL_HOLE_GAP + DEFAULT_HOLE_RADIUS
    holes = [
        Hole(centre=_pt(bx + (reach if px > bx else -reach), by + (reach if py > by else -reach)))
        for (px, py), (bx, by) in zip(turns, bends)
    ]
    start = _pt(0.02, path_level[0])
    # The goal: the dead end, the ball's centre 10 mm short of the closing wall's face.
    goal = _pt(turns[-1][0], height - wall_level[inner - 1] - HALF_WALL - 0.010)
    return Maze(
        name="spiral",
        description=(
            f"A long corridor spiralling inwards to a dead end in the middle: {SPIRAL_TURNS} corners, each "
            "with a hole on the inside of the turn. Designed here, unlike the BRIO boards."
        ),
        source=SOURCE,
        field_size=FIELD,
        ball_radius=DEFAULT_BALL_RADIUS,
        walls=walls,
        holes=holes,
        path=[start, *(_pt(*p) for p in turns), goal],
        start=start,
        goal=GoalRegion(centre=goal, radius=0.012),
    )


# ----------------------------------------------------------------------------- slalom

SLALOM_COLUMNS = 7  # columns of holes, evenly across the field: eight lanes between them and the frame
SLALOM_GATE_PATH = 0.026  # m from the frame to the path where it crosses a column's open end
SLALOM_GATE_CLEAR = 0.0385  # m from the frame to the rim of the hole closing a gate
SLALOM_STUB = 0.030  # m: each column's closed end is a short wall from the frame
SLALOM_STUB_GAP = 0.003  # m between the stub's end and the first hole
SLALOM_HOLE_PITCH = 0.025  # m between holes along a column, at most: gaps narrower than the ball
SLALOM_FRAME_PATH = 0.012  # m from the frame to the path in the two outer lanes
SLALOM_GOAL_DEPTH = 0.020  # m from the frame at the last lane's end to the goal's centre


def slalom() -> Maze:
    width, height = FIELD
    pitch = width / (SLALOM_COLUMNS + 1)
    # Along each column, from the frame at its open end: the first hole's centre (the gate's far
    # side) and, counting from the other frame, the last one's (just short of the stub).
    gate_hole = SLALOM_GATE_CLEAR + DEFAULT_HOLE_RADIUS
    stub_hole = SLALOM_STUB + HALF_WALL + SLALOM_STUB_GAP + DEFAULT_HOLE_RADIUS
    walls, holes = [], []
    for k in range(1, SLALOM_COLUMNS + 1):
        x = k * pitch
        gate_at_bottom = k % 2 == 1  # the gates alternate: the path goes down a lane, up the next
        count = math.ceil((height - gate_hole - stub_hole) / SLALOM_HOLE_PITCH) + 1
        for i in range(count):
            along = gate_hole + i * (height - gate_hole - stub_hole) / (count - 1)
            holes.append(Hole(centre=_pt(x, along if gate_at_bottom else height - along)))
        stub = (height - SLALOM_STUB, height) if gate_at_bottom else (0.0, SLALOM_STUB)
        walls.append(Wall(a=_pt(x, stub[0]), b=_pt(x, stub[1])))
    # The path: down lane 0, through the first column's gate, up lane 1, and so on. It keeps to the
    # middle of the lanes between columns, and in the two outer lanes beside the frame, where a
    # person lets the ball roll along it.
    low, high = SLALOM_GATE_PATH, height - SLALOM_GATE_PATH
    lanes = [SLALOM_FRAME_PATH, *((k + 0.5) * pitch for k in range(1, SLALOM_COLUMNS)), width - SLALOM_FRAME_PATH]
    start = _pt(lanes[0], high)
    goal_at_top = SLALOM_COLUMNS % 2 == 1  # the last lane runs up after an odd number of columns
    goal = _pt(lanes[-1], height - SLALOM_GOAL_DEPTH if goal_at_top else SLALOM_GOAL_DEPTH)
    turns = []
    for k, x in enumerate(lanes):
        turns += [_pt(x, high), _pt(x, low)] if k % 2 == 0 else [_pt(x, low), _pt(x, high)]
    path = [start, *turns[1:-1], goal]  # lane 0 begins at the start; the last lane ends at the goal
    return Maze(
        name="slalom",
        description=(
            f"An open field, walls only at the ends of {SLALOM_COLUMNS} columns of holes: the marked path "
            "weaves through the gaps, down and up the hole-lined lanes between the columns. Designed here, "
            "unlike the BRIO boards."
        ),
        source=SOURCE,
        field_size=FIELD,
        ball_radius=DEFAULT_BALL_RADIUS,
        walls=walls,
        holes=holes,
        path=path,
        start=start,
        goal=GoalRegion(centre=goal, radius=0.012),
    )


DESIGNS = (spiral, slalom)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    default_out = Path(__file__).resolve().parents[1] / "labyrinth_core" / "sim" / "mazes"
    parser.add_argument("--out", type=Path, default=default_out, help="folder to write the maze files into")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    for design in DESIGNS:
        maze = design()
        atomic_write_text(args.out / f"{maze.name}.json", maze.to_json())
        print(f"wrote {maze.name}: {len(maze.walls)} walls, {len(maze.holes)} holes, path {maze.path_length:.3f} m")


if __name__ == "__main__":
    main()
