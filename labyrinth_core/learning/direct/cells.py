"""A state's cell as one integer: (x, y, vx, vy, tilt x, tilt y) cut into the paper's widths.

A coordinate v lies in cell floor(v / width), so a value on an edge starts the cell above it.
Values that sit on an edge up to rounding (the tilt moves in steps of exactly one cell width,
and 3 × 0.01 is not 0.03 in binary) are nudged by `EDGE_TOLERANCE` of a cell before the floor,
so they fall in the cell their exact value names. Outside the field, the speed limit or the
tilt limit the outermost cells take everything.
"""

from __future__ import annotations

import math

import numpy as np

from ...sim.maze import Maze
from .config import DirectQConfig

EDGE_TOLERANCE = 1e-6  # of a cell width; far above float rounding, far below any physical motion


class StateCells:
    """Keys of states given as a (6, B) array of rows x, y, vx, vy, tilt x, tilt y."""

    def __init__(self, maze: Maze, cfg: DirectQConfig, max_tilt: float) -> None:
        width, height = maze.field_size
        widths = [cfg.position_cell, cfg.position_cell, cfg.velocity_cell, cfg.velocity_cell,
                  cfg.tilt_cell, cfg.tilt_cell]
        lo = [0.0, 0.0, -cfg.max_speed, -cfg.max_speed, -max_tilt, -max_tilt]
        hi = [width, height, cfg.max_speed, cfg.max_speed, max_tilt, max_tilt]
        first = np.array([math.floor(a / w + EDGE_TOLERANCE) for a, w in zip(lo, widths)], dtype=np.int64)
        last = np.array([math.floor(b / w + EDGE_TOLERANCE) for b, w in zip(hi, widths)], dtype=np.int64)
        self.counts = last - first + 1  # cells along each coordinate
        self.n_cells = int(np.prod(self.counts))
        self._scale = (1.0 / np.array(widths))[:, None]
        self._shift = (EDGE_TOLERANCE - first.astype(float))[:, None]  # so that the first cell is 0
        self._top = (self.counts - 1).astype(float)[:, None]
        strides = np.ones(6, dtype=np.int64)
        for i in range(4, -1, -1):
            strides[i] = strides[i + 1] * self.counts[i + 1]
        self._strides = strides.astype(float)  # exact: every key is far below 2**53

    def indices(self, states: np.ndarray) -> np.ndarray:
        """Cell index along each coordinate, (6, B), counted from each coordinate's first cell."""
        v = np.multiply(states, self._scale)
        v += self._shift
        np.floor(v, out=v)
        np.maximum(v, 0.0, out=v)
        np.minimum(v, self._top, out=v)
        return v

    def keys(self, states: np.ndarray) -> np.ndarray:
        """One integer per state (B,), in [0, n_cells)."""
        return (self._strides @ self.indices(states)).astype(np.int64)


class CellKeys:
    """`StateCells.keys` of B states read in place from (4, B) rows x, y, vx, vy and (2, B) rows tilt x,
    tilt y (the batched simulator's own storage: no copy of the state), each plus a fixed
    offset per column, with the same arithmetic into buffers kept between calls."""

    def __init__(self, cells: StateCells, offsets: np.ndarray) -> None:
        n = len(offsets)
        self._scale = np.ascontiguousarray(np.broadcast_to(cells._scale, (6, n)))  # arrays: quicker than scalars
        self._shift = np.ascontiguousarray(np.broadcast_to(cells._shift, (6, n)))
        self._top = np.ascontiguousarray(np.broadcast_to(cells._top, (6, n)))
        # Rows 0-5 the cell indices, row 6 the offsets (stride 1): one product sums both, exactly,
        # as every key plus offset is far below 2**53.
        self._strides = np.append(cells._strides, 1.0)
        self._v = np.empty((7, n))
        self._v[6] = offsets
        self._sum = np.empty(n)

    def __call__(self, motion: np.ndarray, tilt: np.ndarray) -> np.ndarray:
        """Keys plus offsets (B,), a new array."""
        v = self._v
        np.multiply(motion, self._scale[:4], out=v[:4])
        np.multiply(tilt, self._scale[4:], out=v[4:6])
        idx = v[:6]
        idx += self._shift
        np.floor(idx, out=idx)
        np.maximum(idx, 0.0, out=idx)
        np.minimum(idx, self._top, out=idx)
        return np.matmul(self._strides, v, out=self._sum).astype(np.int64)
