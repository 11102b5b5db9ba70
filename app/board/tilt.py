"""Grab the board and push it: a drag on the board becomes a tilt command.

The board tilts towards where the pointer is pushed, as if the player pressed the board down
at the pointer: moving the pointer by d metres across the board (measured on the board's
own plane, so it does not depend on how far the camera is or how it looks at the board)
changes the tilt by `gain · d` from the tilt the board had when it was grabbed. Letting
go leaves the tilt where it was, like the real knobs.

World axes are the board's axes when it is level (x along the field's width, y along its
height, z up): a positive x tilt rolls the ball towards +x.
"""

from __future__ import annotations

import numpy as np

DEFAULT_GAIN = 2.0  # rad per metre: a 7 cm push reaches the 0.14 rad limit


def on_plane(pointer: np.ndarray, camera: np.ndarray, plane_z: float) -> np.ndarray:
    """Where the line of sight through `pointer` meets the level plane z = plane_z (x, y).

    viser reports a dragged pointer on a plane facing the camera; re-projecting it along
    the line of sight gives the board point under the cursor. If the line of sight does not
    reach the plane (a camera level with the board), the pointer's own x, y is used.
    """
    pointer = np.asarray(pointer, dtype=float)
    camera = np.asarray(camera, dtype=float)
    ray = pointer - camera
    if abs(ray[2]) < 1e-9:
        return pointer[:2].copy()
    t = (plane_z - camera[2]) / ray[2]
    if t <= 0:
        return pointer[:2].copy()
    return camera[:2] + t * ray[:2]


class DragTilt:
    def __init__(self, max_tilt: float, gain: float = DEFAULT_GAIN) -> None:
        self.max_tilt = max_tilt
        self.gain = gain
        self._grab: np.ndarray | None = None
        self._plane_z = 0.0
        self._tilt0 = np.zeros(2)
        self._rebase: tuple[float, float] | None = None

    @property
    def active(self) -> bool:
        return self._grab is not None

    def begin(self, grab_point, camera, tilt) -> None:
        """A drag started at world point `grab_point` with the board at `tilt` (commanded)."""
        grab_point = np.asarray(grab_point, dtype=float)
        self._plane_z = float(grab_point[2])
        self._grab = on_plane(grab_point, camera, self._plane_z)
        self._tilt0 = np.asarray(tilt, dtype=float)
        self._rebase = None

    def rebase(self, tilt: tuple[float, float]) -> None:
        """The board was set to `tilt` under the player's hand (the ball was put back after a
        fall): the next pointer position becomes the new grab point, so the board stays there."""
        self._rebase = (float(tilt[0]), float(tilt[1]))

    def update(self, pointer, camera) -> tuple[float, float]:
        """The tilt for the pointer's current world point (on viser's drag plane)."""
        if self._grab is None:
            raise RuntimeError("update() before begin()")
        if self._rebase is not None:
            self._grab = on_plane(pointer, camera, self._plane_z)
            self._tilt0 = np.asarray(self._rebase, dtype=float)
            self._rebase = None
        d = on_plane(pointer, camera, self._plane_z) - self._grab
        tilt = np.clip(self._tilt0 + self.gain * d, -self.max_tilt, self.max_tilt)
        return float(tilt[0]), float(tilt[1])

    def end(self) -> None:
        self._grab = None
