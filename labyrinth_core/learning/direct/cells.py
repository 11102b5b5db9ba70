"""A state's cell as one integer: (x, y, vx, vy, tilt x, tilt y) cut into the paper's widths.

A coordinate v lies in cell floor(v / width), so a value on an edge starts the cell above it.
Values that sit on an edge up to rounding (the tilt moves in steps of exactly one cell width,
and 3 × 0.01 is not 0.03 in binary) are nudged by `EDGE_TOLERANCE` of a cell before the floor,
so they fall in the cell their exact value names. Outside the field, the speed limit or the
tilt limit the outermost cells take everything.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ...sim.maze import Maze
from .config import DirectQConfig

EDGE_TOLERANCE = 1e-6  # of a cell width; far above float rounding, far below any physical motion


@numba.njit(cache=True, nogil=True)
def cell_index(v: float, scale: float, shift: float, top: float) -> float:
    """A coordinate's cell, counted from its first cell and clamped to the outermost ones (a float)."""
    c = math.floor(v * scale + shift)
    if c < 0.0:
        c = 0.0
    if c > top:
        c = top
    return c


@numba.njit(cache=True, nogil=True)
def cell_key(x: float, y: float, vx: float, vy: float, tx: float, ty: float, geom: np.ndarray) -> int:
    """The key of one state; `geom` is `StateCells.geom` (rows scale, shift, top, stride)."""
    return (
        int(cell_index(x, geom[0, 0], geom[1, 0], geom[2, 0])) * int(geom[3, 0])
        + int(cell_index(y, geom[0, 1], geom[1, 1], geom[2, 1])) * int(geom[3, 1])
        + int(cell_index(vx, geom[0, 2], geom[1, 2], geom[2, 2])) * int(geom[3, 2])
        + int(cell_index(vy, geom[0, 3], geom[1, 3], geom[2, 3])) * int(geom[3, 3])
        + int(cell_index(tx, geom[0, 4], geom[1, 4], geom[2, 4])) * int(geom[3, 4])
        + int(cell_index(ty, geom[0, 5], geom[1, 5], geom[2, 5])) * int(geom[3, 5])
    )


@numba.njit(cache=True, nogil=True)
def _indices(states: np.ndarray, geom: np.ndarray, out: np.ndarray) -> None:
    for i in range(6):
        for b in range(states.shape[1]):
            out[i, b] = cell_index(states[i, b], geom[0, i], geom[1, i], geom[2, i])


@numba.njit(cache=True, nogil=True)
def _keys(motion: np.ndarray, tilt: np.ndarray, geom: np.ndarray, offsets: np.ndarray, out: np.ndarray) -> None:
    for b in range(motion.shape[1]):
        out[b] = (
            cell_key(motion[0, b], motion[1, b], motion[2, b], motion[3, b], tilt[0, b], tilt[1, b], geom) + offsets[b]
        )


class StateCells:
    """Keys of states given as a (6, B) array of rows x, y, vx, vy, tilt x, tilt y."""

    def __init__(self, maze: Maze, cfg: DirectQConfig, max_tilt: float) -> None:
        width, height = maze.field_size
        widths = [
            cfg.position_cell,
            cfg.position_cell,
            cfg.velocity_cell,
            cfg.velocity_cell,
            cfg.tilt_cell,
            cfg.tilt_cell,
        ]
        lo = [0.0, 0.0, -cfg.max_speed, -cfg.max_speed, -max_tilt, -max_tilt]
        hi = [width, height, cfg.max_speed, cfg.max_speed, max_tilt, max_tilt]
        first = np.array([math.floor(a / w + EDGE_TOLERANCE) for a, w in zip(lo, widths)], dtype=np.int64)
        last = np.array([math.floor(b / w + EDGE_TOLERANCE) for b, w in zip(hi, widths)], dtype=np.int64)
        self.counts = last - first + 1  # cells along each coordinate
        self.n_cells = int(np.prod(self.counts))
        strides = np.ones(6, dtype=np.int64)
        for i in range(4, -1, -1):
            strides[i] = strides[i + 1] * self.counts[i + 1]
        # Rows: 1 / width, the shift that makes the first cell 0, the last cell, the key's stride
        # (floats: exact, as every key is far below 2**53).
        self.geom = np.ascontiguousarray(
            np.stack(
                [
                    1.0 / np.array(widths),
                    EDGE_TOLERANCE - first.astype(float),
                    (self.counts - 1).astype(float),
                    strides.astype(float),
                ]
            )
        )

    def indices(self, states: np.ndarray) -> np.ndarray:
        """Cell index along each coordinate, (6, B) floats, counted from each coordinate's first cell."""
        states = np.ascontiguousarray(states, dtype=np.float64)
        out = np.empty(states.shape)
        _indices(states, self.geom, out)
        return out

    def keys(self, states: np.ndarray) -> np.ndarray:
        """One integer per state (B,), in [0, n_cells)."""
        states = np.ascontiguousarray(states, dtype=np.float64)
        out = np.empty(states.shape[1], dtype=np.int64)
        _keys(states[:4], states[4:], self.geom, np.zeros(states.shape[1], dtype=np.int64), out)
        return out


class CellKeys:
    """`StateCells.keys` of B states read in place from (4, B) rows x, y, vx, vy and (2, B) rows tilt x,
    tilt y (the batched simulator's own storage: no copy of the state), each plus a fixed offset
    per column."""

    def __init__(self, cells: StateCells, offsets: np.ndarray) -> None:
        self.geom = cells.geom
        self.offsets = np.ascontiguousarray(offsets, dtype=np.int64)

    def __call__(self, motion: np.ndarray, tilt: np.ndarray) -> np.ndarray:
        """Keys plus offsets (B,), a new array."""
        out = np.empty(len(self.offsets), dtype=np.int64)
        _keys(motion, tilt, self.geom, self.offsets, out)
        return out
