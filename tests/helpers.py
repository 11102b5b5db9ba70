"""Mazes and constants that tests in several folders build on (fixtures are in conftest.py)."""

from __future__ import annotations

from labyrinth_core.sim.maze import DEFAULT_BALL_RADIUS, DEFAULT_MAZE, GoalRegion, Hole, Maze, Wall, load_maze

MEDIUM = load_maze(DEFAULT_MAZE)  # brio-medium, the shipped demonstrations' maze (mazes are immutable)

R = DEFAULT_BALL_RADIUS
# A small board: the frame, one free-standing wall with two free ends, one hole.
BOX = Maze(
    name="test-box",
    field_size=(0.2, 0.16),
    walls=[Wall(a=(0.06, 0.08), b=(0.14, 0.08))],
    holes=[Hole(centre=(0.17, 0.04))],
    path=[(0.02, 0.02), (0.18, 0.14)],
    start=(0.03, 0.03),
    goal=GoalRegion(centre=(0.18, 0.14), radius=0.01),
)
ON_WALL = 0.08 + 0.0025 + R  # ball centre y when it rests on top of BOX's wall

CORRIDOR_HOLE = (0.1, 0.13)


def corridor() -> Maze:
    """A straight path along y = 0.1 with a hole beside it (at CORRIDOR_HOLE)."""
    return Maze.model_validate(
        {
            "name": "corridor",
            "field_size": [0.3, 0.2],
            "holes": [{"centre": list(CORRIDOR_HOLE), "radius": 0.0075}],
            "path": [[0.03, 0.1], [0.27, 0.1]],
            "start": [0.03, 0.1],
            "goal": {"centre": [0.27, 0.1], "radius": 0.012},
        }
    )
