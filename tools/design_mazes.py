"""The boards designed here (issue 11), as code: `python -m tools.design_mazes`.

All keep the BRIO boards' physical scale (a 0.276 x 0.231 m field, a 12.7 mm ball, 15 mm holes,
5 mm walls) and differ from them in character, so that the practice learner is measured on boards
no one tuned it on:

- `spiral`: one long corridor winding inwards, twice round, to a dead end in the middle. Nine
  corners; at each turn a hole sits on the inside, where a ball that cuts the corner would roll.
  The marked path keeps to the outside of every turn, into the corner.
- `slalom`: an open field with almost no walls. Seven columns of holes cross it, each open at one
  end (alternately at the bottom and the top) and closed at the other by a short wall, and the
  marked path weaves through the gaps, down and up the hole-lined lanes between the columns:
  guiding the ball, hardly ever rolling on a wall.
- `switchback`: five corridors stacked across the field, joined at alternating ends (a 40 mm
  opening between each dividing wall's end and the frame). Along each corridor two or three holes
  sit against one wall and then the other (4 mm from it, too narrow for the ball), and the marked
  path keeps to the opposite wall past each, crossing the corridor between one hole and the next;
  at a corridor's end it rolls into the corner (or off the end of the wall) and down the frame.
- `rooms`: a 3 x 3 grid of rooms joined by 28 mm doorways, each at a different place in its wall
  (against the frame, against a crossing wall, or in between), with holes beside the doorways and
  in the rooms. The marked path visits all nine rooms in a boustrophedon, along walls and frames
  into corners and across rooms between holes.

- `wedges`: three slanted dividing walls, each fixed to a side frame at its own slope, so the
  corridors between them are wedges and every corner the path rolls into is off the square (no
  wall but the frame is axis-aligned); holes a few millimetres below the walls the path rides, and
  in the openings where a ball cutting the corner would roll.
- `hooks`: two free-standing L-shaped walls in the open field, touching neither the frame nor each
  other; the path rides on top of one arm and under the other, into each hook's corner and off the
  end of its other arm, and round the frames at the start and the end.

Spiral and slalom were used while learner settings were tuned; switchback and rooms were added
later as held-out boards, and no learner was run on them while they were designed; fixes were
later found by reading games on both. `wedges` was added after that as the held-out board: no
learner was run on it before it was measured once; `hooks` after that measurement, as the second.

The generator is deterministic; it writes labyrinth_core/sim/mazes/spiral.json, slalom.json,
switchback.json, rooms.json, wedges.json and hooks.json (the files are committed; tests/sim/test_design_mazes.py
checks that they are what this writes).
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


def _from_mm(p: tuple[float, float]) -> Point:
    """A point given in mm (the rooms', wedges' and hooks' tables), in m."""
    return _pt(p[0] / 1000, p[1] / 1000)


MmSegment = tuple[tuple[float, float], tuple[float, float]]


def _board_from_mm(
    name: str,
    description: str,
    walls: tuple[MmSegment, ...],
    holes: tuple[tuple[float, float], ...],
    path: tuple[tuple[float, float], ...],
) -> Maze:
    """`_board` from tables in mm: walls as (a, b) segments, hole centres, path points."""
    return _board(
        name,
        description,
        [Wall(a=_from_mm(a), b=_from_mm(b)) for a, b in walls],
        [Hole(centre=_from_mm(h)) for h in holes],
        [_from_mm(p) for p in path],
    )


def _board(name: str, description: str, walls: list[Wall], holes: list[Hole], path: list[Point]) -> Maze:
    """A designed board at the BRIO scale: the ball starts at the path's first point, the goal (12 mm)
    is its last."""
    return Maze(
        name=name,
        description=f"{description} Designed here, unlike the BRIO boards.",
        source=SOURCE,
        field_size=FIELD,
        ball_radius=DEFAULT_BALL_RADIUS,
        walls=walls,
        holes=holes,
        path=path,
        start=path[0],
        goal=GoalRegion(centre=path[-1], radius=0.012),
    )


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
    return _board(
        "spiral",
        f"A long corridor spiralling inwards to a dead end in the middle: {SPIRAL_TURNS} corners, each "
        "with a hole on the inside of the turn.",
        walls,
        holes,
        [start, *(_pt(*p) for p in turns), goal],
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
    return _board(
        "slalom",
        f"An open field, walls only at the ends of {SLALOM_COLUMNS} columns of holes: the marked path "
        "weaves through the gaps, down and up the hole-lined lanes between the columns.",
        walls,
        holes,
        path,
    )


# ----------------------------------------------------------------------------- switchback

SWITCHBACK_CORRIDORS = 5  # stacked across the field, top to bottom; the path runs along each in turn
SWITCHBACK_OPENING = 0.040  # m of clear gap between a dividing wall's end and the frame: the way down
SWITCHBACK_PATH_INSET = 0.012  # m from a wall's face to the marked path (the ball rides there)
SWITCHBACK_HOLE_GAP = 0.004  # m between a hole's rim and the wall it sits against: narrower than the ball
SWITCHBACK_HOLES = (2, 3, 2, 3, 2)  # holes along each corridor, alternately against its far and near wall
SWITCHBACK_SWITCH = 0.022  # m past a hole (and before the next) where the path crosses the corridor
SWITCHBACK_GOAL_DEPTH = 0.020  # m from the frame at the last corridor's end to the goal's centre


def switchback() -> Maze:
    width, height = FIELD
    n = SWITCHBACK_CORRIDORS
    clear = (height - (n - 1) * DEFAULT_WALL_THICKNESS) / n  # each corridor's height between wall faces
    # Corridor k (0 at the top) spans lo[k]..hi[k] between faces; it runs to the right when k is even.
    hi = [height - k * (clear + DEFAULT_WALL_THICKNESS) for k in range(n)]
    lo = [h - clear for h in hi]
    walls, holes = [], []
    for k in range(n - 1):
        # The wall under corridor k runs from the frame where corridor k starts to SWITCHBACK_OPENING short
        # of the frame at its far end, where the ball goes down into corridor k + 1.
        y = lo[k] - HALF_WALL
        end = width - SWITCHBACK_OPENING - HALF_WALL
        walls.append(Wall(a=_pt(0.0, y), b=_pt(end, y)) if k % 2 == 0 else Wall(a=_pt(width, y), b=_pt(width - end, y)))
    inset = SWITCHBACK_PATH_INSET
    reach = SWITCHBACK_HOLE_GAP + DEFAULT_HOLE_RADIUS  # a hole's centre from the face of the wall it sits against
    path: list[Point] = []
    for k in range(n):
        rightwards = k % 2 == 0
        at = (lambda s: s) if rightwards else (lambda s: width - s)  # distance along the corridor -> x
        count = SWITCHBACK_HOLES[k]
        # The ball enters every corridor on its floor (the dividing wall below it, or the frame): the
        # first hole sits against the ceiling, the next against the floor, and so on, and the path keeps
        # to the other wall past each, crossing the corridor between one hole and the next.
        floor, ceiling = lo[k] + inset, hi[k] - inset
        along = [(i + 1) * width / (count + 1) for i in range(count)]
        for i, s in enumerate(along):
            against_ceiling = i % 2 == 0
            holes.append(Hole(centre=_pt(at(s), hi[k] - reach if against_ceiling else lo[k] + reach)))
        side = [floor if i % 2 == 0 else ceiling for i in range(count)]
        path.append(_pt(at(inset), floor))
        for i in range(1, count):
            path += [
                _pt(at(along[i - 1] + SWITCHBACK_SWITCH), side[i - 1]),
                _pt(at(along[i] - SWITCHBACK_SWITCH), side[i]),
            ]
        last_side = side[-1]
        if k < n - 1:
            # Into the corner at the far frame (or off the floor's end into the opening), then down along
            # the frame to the corner on the next corridor's floor.
            path.append(_pt(at(width - inset), last_side))
        else:
            path.append(_pt(at(width - SWITCHBACK_GOAL_DEPTH), last_side))
    # Each corridor's first point sits straight below the previous one's last: the drop down the frame.
    return _board(
        "switchback",
        f"{SWITCHBACK_CORRIDORS} stacked corridors joined at alternating ends; in each, holes sit against "
        "one wall and then the other, and the marked path keeps to the far side of each hole, crossing the "
        "corridor between them.",
        walls,
        holes,
        path,
    )


# ----------------------------------------------------------------------------- rooms

# A 3 x 3 grid of rooms (88.7 x 73.7 mm between wall faces). Positions are in mm on the field.
ROOMS_DOOR = 28.0  # mm of clear width in every doorway
# The dividing walls' centre lines, and each one's doorways as (where the clear gap begins, along the
# wall), at a different place in each: against the frame, against a crossing wall, or in between.
ROOMS_VERTICAL = {91.1667: (38.0, 88.0, 203.0), 184.8333: (0.0, 124.3333, 157.3333)}
ROOMS_HORIZONTAL = {76.1667: (217.0,), 154.8333: (0.0,)}
# The marked path, room by room (a boustrophedon: the bottom row left to right, the middle one back,
# the top one out again): along a frame or wall into a doorway, or across a room between holes.
ROOMS_PATH = (
    (12.0, 60.0),
    (12.0, 12.0),
    (76.6667, 12.0),  # room 1: down the frame, along it into the corner
    (76.6667, 52.0),
    (125.0, 52.0),  # up the wall, right through the doorway and across room 2
    (125.0, 12.0),
    (264.0, 12.0),  # down between two holes, along the frame through room 3 into its corner
    (264.0, 55.0),
    (231.0, 55.0),
    (231.0, 90.0),  # up the frame, back above a hole, up through the doorway
    (255.0, 115.0),
    (264.0, 140.3333),  # room 4: round a hole into the corner
    (105.6667, 140.3333),
    (105.6667, 102.0),  # under the ceiling through room 5 into its corner, down the wall
    (12.0, 102.0),
    (12.0, 219.0),  # across room 6, up the frame through the doorway into room 7's corner
    (35.0, 219.0),
    (55.0, 200.0),
    (75.0, 219.0),  # along the top frame, down round a hole on it and back
    (120.0, 219.0),
    (160.0, 174.0),  # along the top frame into room 8, down past a hole
    (235.0, 174.0),
    (235.0, 219.0),
    (264.0, 219.0),  # through the last doorway, up short of a hole, into the corner
    (264.0, 198.0),  # and down the frame to the goal
)
ROOMS_HOLES = (
    (45.0, 38.0),
    (40.0, 62.0),  # room 1: in the middle, away from the frame the path runs down
    (107.0, 28.0),
    (150.0, 35.0),
    (145.0, 55.0),  # room 2: either side of the way down, beyond the turn
    (231.0, 25.0),
    (205.0, 45.0),
    (245.0, 35.0),  # room 3: under the doorway, and either side of the way to it
    (228.0, 118.0),
    (205.0, 125.0),  # room 4: on the straight way up, and beside the ceiling
    (140.0, 115.0),
    (120.0, 90.0),  # room 5: in the middle, and below the turn into the doorway
    (25.0, 85.0),
    (50.0, 125.0),  # room 6: either side of the way across
    (55.0, 224.0),
    (30.0, 180.0),
    (70.0, 175.0),  # room 7: on the top frame's line, and inside the corner
    (150.0, 212.0),
    (115.0, 180.0),  # room 8: on the top frame's line, and below the way down
    (256.0, 174.0),
    (215.0, 205.0),  # room 9: on the straight way to the goal, and beside the way up
)


def _wall_with_doors(a: Point, b: Point, doors: tuple[float, ...]) -> list[Wall]:
    """The wall a -> b (mm, axis-aligned) less a ROOMS_DOOR gap starting at each of `doors` (mm along
    the axis it runs on); pieces shorter than a wall's thickness are left out."""
    axis = 0 if a[1] == b[1] else 1
    cuts = [a[axis]]
    for lo in doors:
        cuts += [lo - HALF_WALL * 1000, lo + ROOMS_DOOR + HALF_WALL * 1000]
    cuts.append(b[axis])
    walls = []
    for lo, hi in zip(cuts[::2], cuts[1::2]):
        lo, hi = max(lo, a[axis]), min(hi, b[axis])
        if hi - lo < DEFAULT_WALL_THICKNESS * 1000:
            continue
        p, q = list(a), list(a)
        p[axis], q[axis] = lo, hi
        walls.append(Wall(a=_from_mm(p), b=_from_mm(q)))
    return walls


def rooms() -> Maze:
    width, height = (1000 * side for side in FIELD)
    walls = []
    for y, doors in ROOMS_HORIZONTAL.items():
        walls += _wall_with_doors((0.0, y), (width, y), doors)
    for x, doors in ROOMS_VERTICAL.items():
        walls += _wall_with_doors((x, 0.0), (x, height), doors)
    path = [_from_mm(p) for p in ROOMS_PATH]
    return _board(
        "rooms",
        "Nine rooms in a 3 x 3 grid, joined by doorways at a different place in each wall; holes beside "
        "the doorways and in the rooms. The marked path runs through all nine, along walls and across "
        "rooms between holes.",
        walls,
        [Hole(centre=_from_mm(h)) for h in ROOMS_HOLES],
        path,
    )


# ----------------------------------------------------------------------------- wedges

# mm. Three slanted dividing walls, each fixed to a side frame and 60 mm short of the other, at
# different slopes, so every corridor between them is a wedge (36 to 68 mm between faces) and
# every corner the path rolls into is off the square: no wall of this board but the frame is
# axis-aligned.
WEDGES_WALLS = (((0.0, 40.0), (216.0, 70.0)), ((276.0, 125.0), (60.0, 105.0)), ((0.0, 175.0), (216.0, 160.0)))
WEDGES_PATH = (
    (15.0, 13.0),
    (262.0, 13.0),  # right along the bottom frame, into its corner
    (262.0, 110.0),
    (70.0, 93.0),  # up the right frame to under the second wall, left along it
    (14.0, 95.0),
    (14.0, 160.0),  # off its end, across to the left frame and up it
    (200.0, 148.0),  # right along the third wall's underside (it falls to the right)
    (262.0, 150.0),
    (262.0, 218.0),  # off its end to the right frame, up into the top corner
    (22.0, 218.0),
)  # and left along the top frame to the goal
# in the corridors, a few millimetres below the walls the path rides (a ball that lets go of the wall
# drops into them), and in the openings where a ball cutting the corner would roll
WEDGES_HOLES = (
    (150.0, 36.0),
    (238.0, 92.0),
    (150.0, 86.0),
    (36.0, 130.0),
    (100.0, 142.0),
    (235.0, 172.0),
    (150.0, 203.0),
    (70.0, 203.0),
)


def wedges() -> Maze:
    return _board_from_mm(
        "wedges",
        "Three slanted dividing walls at different slopes, each fixed to a side frame, make wedge-shaped "
        "corridors joined at alternating ends; holes in the corridors and the openings. Every corner the "
        "marked path rolls into is off the square.",
        WEDGES_WALLS,
        WEDGES_HOLES,
        WEDGES_PATH,
    )


# ----------------------------------------------------------------------------- hooks

# mm. Two free-standing L-shaped walls (hooks) in the open field, touching neither the frame nor each
# other. The frame carries the ball along the bottom and up the left side; it leaves the frame in open
# field, rides on top of one hook's arm and under the other's, rolls into each hook's inside corner and
# off the end of its other arm, and the frame carries it round the top to the goal.
HOOKS_WALLS = (
    ((40.0, 50.0), (110.0, 50.0)),
    ((110.0, 50.0), (110.0, 100.0)),  # hook A, open up and left
    ((140.0, 150.0), (210.0, 150.0)),
    ((210.0, 150.0), (210.0, 100.0)),
)  # hook B, open down and left
HOOKS_PATH = (
    (255.0, 30.0),
    (255.0, 13.35),  # down onto the bottom frame
    (13.35, 13.35),
    (13.35, 78.0),  # left along it into the corner, up the left frame and off it
    (50.0, 78.0),
    (50.0, 58.85),  # right, and down onto hook A's lower arm
    (101.15, 58.85),
    (101.15, 110.0),  # right along it into the corner, up the other arm and off its end
    (150.0, 141.15),
    (201.15, 141.15),  # across to under hook B's upper arm, along it into the corner
    (201.15, 80.0),
    (263.65, 80.0),  # down the other arm and off its end, right to the frame
    (263.65, 217.65),
    (13.35, 217.65),  # up the right frame into the corner, along the top frame
    (13.35, 150.0),
)  # and down the left frame to the goal
# a few millimetres inside the frames the path rides, where a ball that misses an arm or leaves it too
# early rolls, and either side of the way across to the right frame
HOOKS_HOLES = (
    (90.0, 32.0),
    (180.0, 32.0),
    (32.0, 40.0),
    (35.0, 97.0),
    (82.0, 110.0),
    (127.0, 146.0),
    (180.0, 118.0),
    (232.0, 100.0),
    (232.0, 60.0),
    (243.0, 170.0),
    (150.0, 198.0),
    (30.0, 125.0),
)


def hooks() -> Maze:
    return _board_from_mm(
        "hooks",
        "Two free-standing L-shaped walls in the open field, touching neither the frame nor each other: the "
        "marked path rides on top of one arm and under the other, into each hook's corner and off the end of "
        "its other arm, then round the frame to the goal; holes where a ball that misses an arm would roll.",
        HOOKS_WALLS,
        HOOKS_HOLES,
        HOOKS_PATH,
    )


DESIGNS = (spiral, slalom, switchback, rooms, wedges, hooks)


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
