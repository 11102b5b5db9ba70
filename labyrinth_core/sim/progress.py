"""Progress along the marked path: for any ball position, how far it still has to go.

A position is projected onto the nearest path segment it can *see* (the sight line crosses
no wall), so a ball on one side of a wall never counts as being on the path beyond it.
The choice of segment is precomputed on a grid; the projection itself is exact.
"""

from __future__ import annotations

import numpy as np

from .geometry import MIN_LENGTH_SQ, project_onto_segments, segment_offsets, segment_param, segments_intersect
from .maze import Maze


class PathProgress:
    """Arc length along the marked path, and the distance still to go, for ball positions."""

    def __init__(self, maze: Maze, cell: float = 0.002, candidates: int = 8) -> None:
        self.cell = cell
        pts = maze.path_points
        self._a = pts[:-1].copy()
        self._d = np.diff(pts, axis=0)
        self._seg_len = np.linalg.norm(self._d, axis=1)
        self._len_sq = np.maximum(self._seg_len**2, MIN_LENGTH_SQ)
        self._s0 = np.concatenate([[0.0], np.cumsum(self._seg_len)[:-1]])
        self.length = float(self._seg_len.sum())
        width, height = maze.field_size
        self._nx = int(np.ceil(width / cell))
        self._ny = int(np.ceil(height / cell))
        self._table = self._build_table(maze, candidates)
        # Python copies for the scalar lookups: indexing a numpy array costs ~100 ns a time.
        self._flat = self._table.ravel().tolist()
        self._a_l = self._a.tolist()
        self._d_l = self._d.tolist()
        self._len_sq_l = self._len_sq.tolist()
        self._s0_l = self._s0.tolist()
        self._seg_len_l = self._seg_len.tolist()

    def _build_table(self, maze: Maze, candidates: int) -> np.ndarray:
        xs = (np.arange(self._nx) + 0.5) * self.cell
        ys = (np.arange(self._ny) + 0.5) * self.cell
        gx, gy = np.meshgrid(xs, ys, indexing="ij")
        centres = np.stack([gx.ravel(), gy.ravel()], axis=1)
        t, dist = project_onto_segments(centres, self._a, self._a + self._d)
        order = np.argsort(dist, axis=1)[:, :candidates]
        chosen = order[:, 0].copy()
        found = np.zeros(len(centres), dtype=bool)
        walls = maze.all_walls
        wa = np.array([w.a for w in walls])[None, :, :]
        wb = np.array([w.b for w in walls])[None, :, :]
        for k in range(order.shape[1]):
            seg = order[:, k]
            tk = t[np.arange(len(centres)), seg]
            target = self._a[seg] + tk[:, None] * self._d[seg]
            blocked = segments_intersect(centres[:, None, :], target[:, None, :], wa, wb).any(axis=1)
            take = ~found & ~blocked
            chosen[take] = seg[take]
            found |= take
        return chosen.reshape(self._nx, self._ny).astype(np.int16)

    def arc_length(self, x: float, y: float) -> float:
        """Distance travelled along the path at the projection of (x, y), in metres."""
        i = int(x / self.cell)
        j = int(y / self.cell)
        i = 0 if i < 0 else self._nx - 1 if i >= self._nx else i
        j = 0 if j < 0 else self._ny - 1 if j >= self._ny else j
        k = self._flat[i * self._ny + j]
        ax, ay = self._a_l[k]
        dx, dy = self._d_l[k]
        return self._s0_l[k] + segment_param(x, y, ax, ay, dx, dy, self._len_sq_l[k]) * self._seg_len_l[k]

    def to_go(self, x: float, y: float) -> float:
        """Distance still to go along the path to the goal, in metres."""
        return self.length - self.arc_length(x, y)

    def arc_length_many(self, xy: np.ndarray) -> np.ndarray:
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        i = np.clip((xy[:, 0] / self.cell).astype(int), 0, self._nx - 1)
        j = np.clip((xy[:, 1] / self.cell).astype(int), 0, self._ny - 1)
        k = self._table[i, j].astype(int)
        a, d = self._a[k], self._d[k]
        t, _, _ = segment_offsets(xy[:, 0], xy[:, 1], a[:, 0], a[:, 1], d[:, 0], d[:, 1], self._len_sq[k])
        return self._s0[k] + t * self._seg_len[k]

    def point_at(self, s: float) -> tuple[float, float]:
        """The point on the path at arc length s (clamped to the path)."""
        s = min(max(s, 0.0), self.length)
        k = int(np.searchsorted(self._s0, s, side="right") - 1)
        k = min(max(k, 0), len(self._seg_len) - 1)
        t = (s - self._s0[k]) / self._seg_len[k] if self._seg_len[k] > 0 else 0.0
        p = self._a[k] + min(t, 1.0) * self._d[k]
        return float(p[0]), float(p[1])
