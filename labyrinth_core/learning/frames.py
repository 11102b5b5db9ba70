"""Canonical frames: all walls and corners are dynamically alike, so each primitive is learned
and performed in a frame aligned with the wall or corner it involves.

A frame is an orthogonal 2x2 matrix R (a rotation, or a rotation and a mirror) taking board
vectors to canonical ones: c = R b, b = R^T c. Positions, velocities, board tilts and tilt
commands are all vectors of the board plane (a tilt along +x rolls the ball towards +x), so
one R transforms them all. The physics is the same in every such frame as long as R maps the
board's axes onto axes (the tilt limits are per axis): walls of BRIO boards are axis-aligned,
so wall and corner frames are exact symmetries.

The canonical layouts:
- walls: the floor is the wall the motion runs along (its normal, from wall to ball, is +y)
  and the primitive moves the ball towards +x along it; when it hardly moves along it (a
  Corner), the other wall of the corner stands at +x (its normal is -x);
- no wall (Guide): +x points from the start to the subgoal, and the start velocity has +y >= 0.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

EPS = 1e-9
ALONG_MIN = 0.005  # m: displacement along the floor wall below which the other wall orients the frame


def _unit(v: np.ndarray) -> np.ndarray | None:
    n = float(np.hypot(v[0], v[1]))
    return v / n if n > EPS else None


def _perp(n: np.ndarray) -> np.ndarray:
    return np.array([n[1], -n[0]])  # n rotated by -90 degrees


def frame_matrix(
    normals: Sequence[Sequence[float]], start: Sequence[float], subgoal: Sequence[float], velocity: Sequence[float]
) -> np.ndarray:
    """R for a primitive involving walls with these unit `normals` (wall towards ball), from the
    start position towards the subgoal position, starting with `velocity`."""
    start = np.asarray(start, dtype=float)[:2]
    u = np.asarray(subgoal, dtype=float)[:2] - start
    v = np.asarray(velocity, dtype=float)[:2]
    ns = [m for m in (_unit(np.asarray(n, dtype=float)) for n in normals) if m is not None]
    if not ns:
        x = _unit(u)
        if x is None:
            x = _unit(v)
        if x is None:
            x = np.array([1.0, 0.0])
        y = -_perp(x)  # x rotated by +90 degrees
        if float(v @ y) < -EPS:
            y = -y
        return np.array([x, y])
    # The floor: the wall the motion runs along (the smallest displacement along its normal).
    order = sorted(range(len(ns)), key=lambda i: (abs(float(u @ ns[i])), i))
    floor = ns[order[0]]
    t = _perp(floor)
    along = float(u @ t)
    if abs(along) < ALONG_MIN:  # hardly any motion along the floor (a Corner): +x points at the other wall
        for i in order[1:]:
            other = ns[i]
            towards = _unit(-(other - (other @ floor) * floor))
            if towards is not None:
                return np.array([towards, floor])
        if abs(along) <= 1e-6:
            along = float(v @ t)
    if along < 0:
        t = -t
    return np.array([t, floor])


def snap_to_axes(r: np.ndarray, tol: float = 0.05) -> np.ndarray:
    """Round a frame whose axes lie within `tol` of the board's axes onto them exactly."""
    s = np.round(r)
    # s has integer entries (-1, 0, 1 for a frame), so its determinant is an integer: ad - bc and np.linalg.det
    # (ten times the cost) tell alike whether it is +-1
    if np.abs(r - s).max() <= tol and abs(abs(s[0, 0] * s[1, 1] - s[0, 1] * s[1, 0]) - 1.0) < 1e-9:
        return s
    return r


def to_canonical(r: np.ndarray, states: np.ndarray) -> np.ndarray:
    """(..., 2k) arrays of board-plane vectors (x, y pairs) into the frame."""
    a = np.asarray(states, dtype=float)
    pairs = a.reshape(*a.shape[:-1], -1, 2)
    return (pairs @ r.T).reshape(a.shape)


def to_board(r: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    a = np.asarray(vectors, dtype=float)
    pairs = a.reshape(*a.shape[:-1], -1, 2)
    return (pairs @ r).reshape(a.shape)
