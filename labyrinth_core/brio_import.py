"""One-off converter: the measured BRIO boards in shared/mazes/brio_layouts.json → our maze files.

Run once (`python -m labyrinth_core.brio_import ../shared/mazes/brio_layouts.json`); the
results are committed as labyrinth_core/mazes/brio-*.json and record their source.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from .maze import DEFAULT_HOLE_RADIUS, GoalRegion, Hole, Maze, Wall

# Measured walls that leave the marked path narrower than the ball: (layout, wall index) →
# (end, new point), and the note recorded in the maze's `source`.
CORRECTIONS: dict[tuple[str, int], tuple[str, tuple[float, float], str]] = {
    ("medium", 23): (
        "b",
        (0.0455, 0.04),
        "Wall 23 (x 0.0455) ends at y 0.040, not 0.042: the measured 12.2 mm gap between it and wall 22 "
        "on the marked path is narrower than the 12.7 mm ball.",
    ),
}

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
        notes = []
        for (layout_key, index), (end, point, note) in CORRECTIONS.items():
            if layout_key == key:
                walls[index] = walls[index].model_copy(update={end: point})
                notes.append(note)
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
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "mazes")
    args = parser.parse_args()
    for maze in convert(args.layouts):
        (args.out / f"{maze.name}.json").write_text(maze.to_json())
        print(f"wrote {maze.name}: {len(maze.walls)} walls, {len(maze.holes)} holes, path {maze.path_length:.3f} m")


if __name__ == "__main__":
    main()
