"""One-off converter: the measured BRIO boards in shared/mazes/brio_layouts.json → our maze files.

Run once (`python -m tools.brio_import ../shared/mazes/brio_layouts.json`); the
results are committed as labyrinth_core/mazes/brio-*.json and record their source.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import NamedTuple

from labyrinth_core.demos.atomic import atomic_write_text
from labyrinth_core.sim.maze import DEFAULT_HOLE_RADIUS, GoalRegion, Hole, Maze, Wall


class WallEnd(NamedTuple):
    """Move one end ("a" or "b") of a measured wall from `was` to `point`; `note` goes into the
    maze's source."""

    layout: str
    wall: int
    end: str
    was: tuple[float, float]
    point: tuple[float, float]
    note: str


# Measured wall ends that leave a gap on the marked path narrower than the ball (or less than
# ~1 mm wider, which the passage check cannot resolve): the end moves the few mm that open the
# gap to about 14 mm (the 12.7 mm ball plus ~1.3 mm), keeping it centred on the marked path;
# where a gap needs 4 mm, both ends move 2 mm. A likely cause: the source only uses its walls
# to follow the path, and if its end points are where the real walls stop, our walls' round
# caps (half a thickness, 2.5 mm) make each end-to-end gap up to 5 mm narrower than the board's.
# `labyrinth check-maze` lists what is still blocked (labyrinth_core/maze_check.py).
_HARD = "Hard board: wall ends moved to open gaps on the marked path narrower than the 12.7 mm ball to 14 mm:"
CORRECTIONS: list[WallEnd] = [
    WallEnd(
        "medium",
        23,
        "b",
        (0.0455, 0.042),
        (0.0455, 0.04),
        "Wall 23 (x 0.0455) ends at y 0.040, not 0.042: the measured 12.2 mm gap between it and wall 22 "
        "on the marked path is narrower than the 12.7 mm ball.",
    ),
    WallEnd(
        "hard",
        2,
        "a",
        (0.015, 0.182),
        (0.0165, 0.182),
        "wall 2 starts at x 0.0165, not 0.015 (12.5 mm gap to the frame);",
    ),
    WallEnd(
        "hard",
        5,
        "a",
        (0.015, 0.137),
        (0.0165, 0.137),
        "wall 5 starts at x 0.0165, not 0.015 (12.5 mm gap to the frame);",
    ),
    WallEnd(
        "hard", 41, "b", (0.022, 0.121), (0.022, 0.118), "wall 41 ends at y 0.118, not 0.121 (11.0 mm gap to wall 5);"
    ),
    WallEnd(
        "hard",
        6,
        "a",
        (0.015, 0.0795),
        (0.0165, 0.0795),
        "wall 6 starts at x 0.0165, not 0.015 (12.5 mm gap to the frame);",
    ),
    WallEnd(
        "hard", 44, "b", (0.092, 0.121), (0.092, 0.12), "wall 44 ends at y 0.120, not 0.121 (13.0 mm gap to wall 23);"
    ),
    WallEnd(
        "hard", 21, "a", (0.069, 0.177), (0.069, 0.18), "wall 21 starts at y 0.180, not 0.177 (11.0 mm gap to wall 20);"
    ),
    WallEnd(
        "hard",
        27,
        "a",
        (0.139, 0.169),
        (0.139, 0.171),
        "wall 27 starts at y 0.171, not 0.169 (12.0 mm gap to wall 26);",
    ),
    WallEnd("hard", 26, "a", (0.139, 0.132), (0.139, 0.134), "wall 26 starts at y 0.134, not 0.132,"),
    WallEnd(
        "hard",
        52,
        "b",
        (0.139, 0.117),
        (0.139, 0.115),
        "and wall 52 ends at y 0.115, not 0.117 (10.0 mm gap between them);",
    ),
    WallEnd("hard", 38, "b", (0.231, 0.038), (0.231, 0.036), "wall 38 ends at y 0.036, not 0.038,"),
    WallEnd(
        "hard",
        39,
        "a",
        (0.231, 0.053),
        (0.231, 0.055),
        "and wall 39 starts at y 0.055, not 0.053 (10.0 mm gap between them);",
    ),
    WallEnd(
        "hard",
        31,
        "a",
        (0.231, 0.122),
        (0.231, 0.123),
        "wall 31 starts at y 0.123, not 0.122 (13.0 mm gap to wall 39);",
    ),
    WallEnd(
        "hard", 37, "b", (0.208, 0.075), (0.208, 0.073), "wall 37 ends at y 0.073, not 0.075 (12.0 mm gap to wall 29);"
    ),
    WallEnd(
        "hard",
        36,
        "b",
        (0.185, 0.092),
        (0.185, 0.0885),
        "wall 36 ends at y 0.0885, not 0.092 (10.5 mm gap to wall 14);",
    ),
    WallEnd(
        "hard",
        33,
        "a",
        (0.255, 0.166),
        (0.255, 0.169),
        "wall 33 starts at y 0.169, not 0.166 (11.0 mm gap to wall 34).",
    ),
]
LAYOUT_NOTES = {"hard": _HARD}

DESCRIPTIONS = {
    "easy": "BRIO Labyrinth, easy board: 8 holes.",
    "medium": "BRIO Labyrinth, medium board: 16 holes. The default maze.",
    "hard": "BRIO Labyrinth, hard board: 40 holes.",
}


def convert(layouts_file: Path) -> list[Maze]:
    data = json.loads(layouts_file.read_text())
    width, height = data["field_size_m"]
    thickness = 2 * data["wall_radius_m"]
    mazes = []
    for key, layout in data["layouts"].items():
        walls = [Wall(a=(x0, y), b=(x1, y), thickness=thickness) for x0, x1, y in layout["walls_h"]]
        walls += [Wall(a=(x, y0), b=(x, y1), thickness=thickness) for y0, y1, x in layout["walls_v"]]
        notes = [LAYOUT_NOTES[key]] if key in LAYOUT_NOTES else []
        for fix in CORRECTIONS:
            if fix.layout == key:
                measured = getattr(walls[fix.wall], fix.end)
                if measured != fix.was:  # the layouts file changed under the table
                    raise SystemExit(
                        f"{layouts_file}: layout {key!r} wall {fix.wall} end {fix.end} is {measured}, "
                        f"not {fix.was}; update CORRECTIONS"
                    )
                walls[fix.wall] = walls[fix.wall].model_copy(update={fix.end: fix.point})
                notes.append(fix.note)
        path = [tuple(p) for p in layout["waypoints"]]
        mazes.append(
            Maze(
                name=f"brio-{key}",
                description=DESCRIPTIONS.get(key, f"BRIO Labyrinth, {key} board."),
                source=(
                    f"{data['source']}; converted from shared/mazes/brio_layouts.json layout {key!r}. "
                    f"Hole radius {DEFAULT_HOLE_RADIUS} m (15 mm holes) and the goal region are ours; "
                    "the start is the first waypoint, the goal the last." + "".join(f" {n}" for n in notes)
                ),
                field_size=(width, height),
                walls=walls,
                holes=[Hole(centre=tuple(c)) for c in layout["holes"]],
                path=path,
                start=path[0],
                goal=GoalRegion(centre=path[-1], radius=0.012),
            )
        )
    return mazes


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("layouts", type=Path)
    parser.add_argument(
        "--out", type=Path, default=Path(__file__).resolve().parents[1] / "labyrinth_core" / "sim" / "mazes"
    )
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    for maze in convert(args.layouts):
        out = args.out / f"{maze.name}.json"
        atomic_write_text(out, maze.to_json())
        print(f"wrote {maze.name}: {len(maze.walls)} walls, {len(maze.holes)} holes, path {maze.path_length:.3f} m")


if __name__ == "__main__":
    main()
