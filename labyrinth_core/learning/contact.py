"""Wall contact as an observer sees it: the ball centre within its radius (plus a tolerance) of a
wall's face. The maze is drawn on the board, so its walls are known; the simulator's contact
reports are not used. A coarse grid keeps one query to a handful of exact distance tests.
"""

from __future__ import annotations

import math

from ..sim.geometry import MIN_LENGTH_SQ, segment_param
from ..sim.maze import Maze


class WallProximity:
    """Walls within `tolerance` (m, gap between ball and wall face) of a ball centre."""

    def __init__(self, maze: Maze, tolerance: float = 0.0015, cell: float = 0.004) -> None:
        self.cell = cell
        self.tolerance = tolerance
        self._walls = []
        for w in maze.all_walls:
            (ax, ay), (bx, by) = w.a, w.b
            dx, dy = bx - ax, by - ay
            self._walls.append(
                (ax, ay, dx, dy, max(dx * dx + dy * dy, MIN_LENGTH_SQ), maze.ball_radius + w.thickness / 2 + tolerance)
            )
        self._grid: dict[tuple[int, int], tuple[int, ...]] = {}
        pad = cell * 1.5
        for k, (ax, ay, dx, dy, _, reach) in enumerate(self._walls):
            x0, x1 = sorted((ax, ax + dx))
            y0, y1 = sorted((ay, ay + dy))
            for i in range(int((x0 - reach - pad) // cell), int((x1 + reach + pad) // cell) + 1):
                for j in range(int((y0 - reach - pad) // cell), int((y1 + reach + pad) // cell) + 1):
                    cx, cy = (i + 0.5) * cell, (j + 0.5) * cell
                    if self._distance(k, cx, cy)[0] <= reach + cell:
                        self._grid[(i, j)] = self._grid.get((i, j), ()) + (k,)

    def _distance(self, k: int, x: float, y: float) -> tuple[float, float, float]:
        ax, ay, dx, dy, l2, _ = self._walls[k]
        t = segment_param(x, y, ax, ay, dx, dy, l2)
        ex, ey = x - (ax + t * dx), y - (ay + t * dy)
        return math.sqrt(ex * ex + ey * ey), ex, ey

    def contacts(self, x: float, y: float) -> list[tuple[int, float, float, float]]:
        """(wall index, unit normal from the wall towards the ball, gap) for every wall within tolerance."""
        out = []
        walls = self._walls
        for k in self._grid.get((int(x // self.cell), int(y // self.cell)), ()):
            # `_distance` inlined (this runs every control step): the same operations in the same order.
            ax, ay, dx, dy, l2, reach = walls[k]
            t = ((x - ax) * dx + (y - ay) * dy) / l2
            t = 0.0 if t < 0.0 else 1.0 if t > 1.0 else t
            ex, ey = x - (ax + t * dx), y - (ay + t * dy)
            d = math.sqrt(ex * ex + ey * ey)
            if d <= reach and d > 1e-12:
                out.append((k, ex / d, ey / d, d - reach + self.tolerance))
        return out
