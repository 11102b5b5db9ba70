"""What the practice board shows, without viser: a stored game replayed in a loop on the wall clock,
and the memory's experiences coloured by how practice scaled their distances.

A session keeps its last finished game as float32 arrays t, x, y, tilt_x, tilt_y (one per control
step). `GameLoop` answers "where is the ball and how is the board tilted now", at 1x, holding the
last position for a moment before it starts again. `scale_colours` maps practice's distance
factor of each experience (< 1: brought nearer, so chosen more often; > 1: pushed farther) to
green .. grey .. red on a log scale, saturating at a factor of 2 either way.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from labyrinth_core.errors import LabyrinthError

TRAJECTORY_KEYS = ("t", "x", "y", "tilt_x", "tilt_y")
HOLD_SECONDS = 1.0  # the end of the game stays on the board this long before the replay starts again
NEARER_RGB = np.array((47, 158, 68), dtype=float)  # green
UNCHANGED_RGB = np.array((150, 150, 150), dtype=float)
FARTHER_RGB = np.array((224, 49, 49), dtype=float)  # red
SATURATION = 2.0  # a factor of 2 (or 1/2) is full red (green)
UNCHANGED = 1e-3  # |log2 factor| below this: practice left the experience as it was


class TrajectoryError(LabyrinthError):
    """A stored game that cannot be replayed."""


class GameLoop:
    """A recorded game replayed in a loop at 1x; the first call to `at` starts its clock."""

    def __init__(self, arrays: Mapping[str, np.ndarray]) -> None:
        missing = [k for k in TRAJECTORY_KEYS if k not in arrays]
        if missing:
            raise TrajectoryError(f"the stored game has no {', '.join(missing)}")
        columns = [np.asarray(arrays[k], dtype=float).reshape(-1) for k in TRAJECTORY_KEYS]
        n = len(columns[0])
        if n == 0 or any(len(c) != n for c in columns):
            raise TrajectoryError(
                f"the stored game's arrays are empty or of different lengths "
                f"({', '.join(str(len(c)) for c in columns)})"
            )
        if not all(np.all(np.isfinite(c)) for c in columns):
            raise TrajectoryError("the stored game holds values that are not finite")
        t = columns[0]
        if np.any(np.diff(t) < 0):
            raise TrajectoryError("the stored game's times go backwards")
        self.t = t - t[0]
        self.position = np.stack(columns[1:3], axis=1)
        self.tilt = np.stack(columns[3:5], axis=1)
        self.duration = float(self.t[-1])
        self._start: float | None = None

    @property
    def period(self) -> float:
        return self.duration + HOLD_SECONDS

    def index(self, now: float) -> int:
        """The step shown at wall time `now` (s)."""
        if self._start is None:
            self._start = now
        played = (now - self._start) % self.period
        return int(min(np.searchsorted(self.t, played, side="right") - 1, len(self.t) - 1))

    def at(self, now: float) -> tuple[tuple[float, float], tuple[float, float]]:
        """(tilt, ball position) at wall time `now`."""
        i = self.index(now)
        return (float(self.tilt[i, 0]), float(self.tilt[i, 1])), (
            float(self.position[i, 0]),
            float(self.position[i, 1]),
        )


def scale_colours(scales: np.ndarray) -> np.ndarray:
    """(n, 3) uint8 colours of practice's distance factors: green nearer, grey unchanged, red farther."""
    s = np.asarray(scales, dtype=float).reshape(-1)
    level = np.clip(np.log2(np.clip(s, 1e-9, None)) / np.log2(SATURATION), -1.0, 1.0)[:, None]
    towards = np.where(level < 0, NEARER_RGB, FARTHER_RGB)
    rgb = UNCHANGED_RGB + np.abs(level) * (towards - UNCHANGED_RGB)
    return np.rint(rgb).astype(np.uint8)


def scale_counts(scales: np.ndarray) -> tuple[int, int, int]:
    """How many experiences practice brought nearer, left unchanged, pushed farther."""
    level = np.log2(np.clip(np.asarray(scales, dtype=float), 1e-9, None))
    return int(np.sum(level < -UNCHANGED)), int(np.sum(np.abs(level) <= UNCHANGED)), int(np.sum(level > UNCHANGED))
