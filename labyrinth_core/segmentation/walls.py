"""The maze's walls as the segmenter sees them: segments with thickness, ends, and normals."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..sim.geometry import segment_offsets
from ..sim.maze import Maze


@dataclass(frozen=True)
class WallSet:
    """All walls (the maze's, then the frame's) as arrays.

    Wall indices match `physics.WallContact.wall` and `PrimitiveInstance.walls`.
    """

    a: np.ndarray  # (M, 2)
    b: np.ndarray  # (M, 2)
    half_thickness: np.ndarray  # (M,)
    ball_radius: float
    maze_walls: int  # walls [0, maze_walls) are the maze's, the rest the frame's

    @classmethod
    def from_maze(cls, maze: Maze) -> WallSet:
        walls = maze.all_walls
        a = np.array([w.a for w in walls], dtype=float)
        b = np.array([w.b for w in walls], dtype=float)
        half = np.array([w.thickness / 2 for w in walls], dtype=float)
        return cls(a, b, half, float(maze.ball_radius), len(maze.walls))

    def along(self, wall: int, point: np.ndarray) -> tuple[float, float]:
        """How far `point` lies along the wall from its end a (m; negative before it), and the wall's length."""
        d = self.direction(wall)
        return float((np.asarray(point) - self.a[wall]) @ d), float((self.b[wall] - self.a[wall]) @ d)

    def at_end(self, wall: int, point: np.ndarray, reach: float) -> bool:
        """Is `point` (a ball centre) within `reach` of one of the wall's ends, along the wall, or past it?"""
        s, length = self.along(wall, point)
        return s <= reach or s >= length - reach

    def subset(self, walls: np.ndarray) -> WallSet:
        """The given walls only (indices into this set, ascending)."""
        idx = np.asarray(walls, dtype=int)
        return WallSet(
            self.a[idx], self.b[idx], self.half_thickness[idx], self.ball_radius, int((idx < self.maze_walls).sum())
        )

    def __len__(self) -> int:
        return len(self.a)

    def measure(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """For each point and wall: projection parameter t (0..1), gap between ball and wall
        surface (m, negative when pressed in), and unit normal from the wall to the ball.

        Returns t (P, M), gap (P, M), normal (P, M, 2).
        """
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        t, offx, offy = self._offsets(p)
        dist = np.sqrt(offx * offx + offy * offy)
        inv = 1.0 / np.maximum(dist, 1e-12)
        normal = np.empty(dist.shape + (2,))
        np.multiply(offx, inv, out=normal[..., 0])
        np.multiply(offy, inv, out=normal[..., 1])
        return t, dist - self._reach[None, :], normal

    def gaps(self, points: np.ndarray) -> np.ndarray:
        """(P, M) gap between ball and wall surface only (see `measure`)."""
        _, offx, offy = self._offsets(np.asarray(points, dtype=float).reshape(-1, 2))
        return np.sqrt(offx * offx + offy * offy) - self._reach[None, :]

    @property
    def _reach(self) -> np.ndarray:
        return self.half_thickness + self.ball_radius

    def _offsets(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        # Plain per-axis arithmetic: several times faster than einsum over a last axis of 2.
        d = self.b - self.a
        return segment_offsets(p[:, 0:1], p[:, 1:2], self.a[:, 0], self.a[:, 1], d[:, 0], d[:, 1])

    def direction(self, wall: int) -> np.ndarray:
        d = self.b[wall] - self.a[wall]
        return d / max(float(np.linalg.norm(d)), 1e-12)
