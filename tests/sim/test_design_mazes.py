"""The boards designed for issue 11 are what tools/design_mazes.py writes, and keep the BRIO scale."""

from __future__ import annotations

import subprocess
import sys
from importlib import resources
from pathlib import Path

import pytest

from labyrinth_core.sim.maze import DEFAULT_HOLE_RADIUS, DEFAULT_WALL_THICKNESS, builtin_maze_names, load_maze
from tools.design_mazes import DESIGNS, FIELD, SOURCE

REPO = Path(__file__).resolve().parents[2]


def test_the_generator_writes_the_shipped_files_byte_for_byte(tmp_path: Path) -> None:
    subprocess.run(
        [sys.executable, "-m", "tools.design_mazes", "--out", str(tmp_path)], cwd=REPO, check=True, capture_output=True
    )
    written = sorted(p.name for p in tmp_path.iterdir())
    assert (
        written
        == sorted(f"{design().name}.json" for design in DESIGNS)
        == ["hooks.json", "rooms.json", "slalom.json", "spiral.json", "switchback.json", "wedges.json"]
    )
    for name in written:
        shipped = (resources.files("labyrinth_core.sim") / "mazes" / name).read_bytes()
        assert (tmp_path / name).read_bytes() == shipped, f"{name} differs from python -m tools.design_mazes"


@pytest.mark.parametrize("design", DESIGNS, ids=lambda d: d.__name__)
def test_designed_boards_are_built_ins_at_the_brio_scale(design) -> None:
    maze = design()
    assert maze.name in builtin_maze_names() and load_maze(maze.name) == maze
    assert maze.source == SOURCE and "designed for labyrinth, issue 11" in maze.source
    assert maze.field_size == FIELD == load_maze("brio-medium").field_size
    assert maze.ball_radius == load_maze("brio-medium").ball_radius
    assert {h.radius for h in maze.holes} == {DEFAULT_HOLE_RADIUS}
    assert {w.thickness for w in maze.walls} == {DEFAULT_WALL_THICKNESS}
