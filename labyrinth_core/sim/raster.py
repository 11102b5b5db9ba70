"""The board seen from above as an RGB array: what the Gymnasium env's `render()` returns.

The same view as the maze pictures (`labyrinth mazes show --png`: x to the right, y up), drawn with
numpy alone so that the simulator layer needs no plotting library: the board, the marked path, the
holes, the walls, the goal and the ball. The static board is drawn once; each frame adds the ball.
"""

from __future__ import annotations

import numpy as np

from .maze import Maze

PIXELS_PER_M = 1600  # a BRIO board (0.276 x 0.231 m) is 442 x 370 pixels
BOARD = (222, 196, 150)  # light wood
PATH = (70, 110, 200)
HOLE = (30, 30, 30)
WALL = (120, 80, 40)
GOAL = (230, 180, 30)
BALL = (190, 195, 205)
PATH_WIDTH_M = 0.0015


class TopView:
    """`TopView(maze).frame(position)`: the board with the ball at `position` (m), uint8 (H, W, 3)."""

    def __init__(self, maze: Maze, pixels_per_m: float = PIXELS_PER_M) -> None:
        self.maze = maze
        self.scale = pixels_per_m
        width, height = maze.field_size
        self.shape = (max(1, round(height * pixels_per_m)), max(1, round(width * pixels_per_m)))
        self.background = self._board()

    def _centres(self) -> tuple[np.ndarray, np.ndarray]:
        """The board coordinates (m) of every pixel's centre: row 0 is the top edge (largest y)."""
        rows, cols = self.shape
        x = (np.arange(cols) + 0.5) / self.scale
        y = self.maze.field_size[1] - (np.arange(rows) + 0.5) / self.scale
        return np.meshgrid(x, y)

    def _board(self) -> np.ndarray:
        image = np.empty((*self.shape, 3), dtype=np.uint8)
        image[:] = BOARD
        x, y = self._centres()
        path = self.maze.path
        for a, b in zip(path, path[1:]):
            image[_near_segment(x, y, a, b, PATH_WIDTH_M / 2)] = PATH
        for hole in self.maze.holes:
            image[(x - hole.centre[0]) ** 2 + (y - hole.centre[1]) ** 2 <= hole.radius**2] = HOLE
        goal = self.maze.goal
        distance = np.hypot(x - goal.centre[0], y - goal.centre[1])
        image[(distance <= goal.radius) & (distance >= goal.radius * 0.7)] = GOAL
        for wall in self.maze.walls:
            image[_near_segment(x, y, wall.a, wall.b, wall.thickness / 2)] = WALL
        return image

    def frame(self, position: tuple[float, float]) -> np.ndarray:
        """A copy of the board with the ball drawn at `position` (only the pixels near it are computed)."""
        image = self.background.copy()
        r = self.maze.ball_radius
        rows, cols = self.shape
        height = self.maze.field_size[1]
        c0, c1 = (max(0, int((position[0] - r) * self.scale)), min(cols, int((position[0] + r) * self.scale) + 2))
        r0, r1 = (
            max(0, int((height - position[1] - r) * self.scale)),
            min(rows, int((height - position[1] + r) * self.scale) + 2),
        )
        if c0 >= c1 or r0 >= r1:
            return image  # the ball is off the drawn board (it never is in a game)
        x = (np.arange(c0, c1) + 0.5) / self.scale
        y = height - (np.arange(r0, r1) + 0.5) / self.scale
        xx, yy = np.meshgrid(x, y)
        inside = (xx - position[0]) ** 2 + (yy - position[1]) ** 2 <= r**2
        image[r0:r1, c0:c1][inside] = BALL
        return image


def _near_segment(
    x: np.ndarray, y: np.ndarray, a: tuple[float, float], b: tuple[float, float], reach: float
) -> np.ndarray:
    """The points (x, y) within `reach` of the segment a-b."""
    ax, ay = a
    dx, dy = b[0] - ax, b[1] - ay
    length2 = dx * dx + dy * dy
    t = np.zeros_like(x) if length2 == 0 else np.clip(((x - ax) * dx + (y - ay) * dy) / length2, 0.0, 1.0)
    return (x - ax - t * dx) ** 2 + (y - ay - t * dy) ** 2 <= reach * reach
