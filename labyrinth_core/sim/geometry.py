"""2-D geometry shared by the maze, the path, the teacher, the segmenter and the learner.

Projection of points onto segments comes in three forms, one per kind of caller, each with the
order of floating-point operations its callers relied on (the teacher's games and the learner's
results depend on them to the last bit):
- `closest_on_segments` / `project_onto_segments` / `point_segment_distance`: every point
  against every segment, as (P, 2) and (S, 2) arrays;
- `segment_offsets`: the same with x and y as separate broadcasting arrays (several times
  faster for large grids and many walls);
- `segment_param`: one point and one segment as plain floats, for per-step lookups, where a
  numpy call would cost more than the arithmetic.
"""

from __future__ import annotations

import numpy as np

MIN_LENGTH_SQ = 1e-18  # m²: a shorter segment is a point (avoids dividing by zero)


def closest_on_segments(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Clamped projection parameter t in [0, 1] and closest point of each segment to each point.

    points: (P, 2); a, b: (S, 2) segment ends. Returns t (P, S) and closest (P, S, 2); a
    segment of zero length projects every point onto its end a.
    """
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    a = np.asarray(a, dtype=float).reshape(-1, 2)
    b = np.asarray(b, dtype=float).reshape(-1, 2)
    d = b - a  # (S, 2)
    length_sq = np.einsum("ij,ij->i", d, d)
    rel = points[:, None, :] - a[None, :, :]  # (P, S, 2)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(length_sq > 0, np.einsum("psk,sk->ps", rel, d) / length_sq, 0.0)
    t = np.clip(t, 0.0, 1.0)
    return t, a[None, :, :] + t[..., None] * d[None, :, :]


def project_onto_segments(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Clamped projection parameter t in [0, 1] and distance of each point to each segment.

    Returns (t, dist), both (P, S).
    """
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    t, closest = closest_on_segments(points, a, b)
    return t, np.linalg.norm(points[:, None, :] - closest, axis=-1)


def point_segment_distance(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from each point to each segment.

    points: (P, 2); a, b: (S, 2) segment ends. Returns (P, S).
    """
    return project_onto_segments(points, a, b)[1]


def segment_offsets(
    x: np.ndarray,
    y: np.ndarray,
    ax: np.ndarray,
    ay: np.ndarray,
    dx: np.ndarray,
    dy: np.ndarray,
    length_sq: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Clamped projection parameter t and offset (x, y) from the closest point of each segment.

    Points (x, y) and segments (start (ax, ay), direction (dx, dy) = end - start) broadcast
    against each other, e.g. x of shape (P, 1) against ax of shape (S,) gives (P, S).
    `length_sq` (dx² + dy², at least MIN_LENGTH_SQ) may be given when the caller keeps it.
    """
    if length_sq is None:
        length_sq = np.maximum(dx * dx + dy * dy, MIN_LENGTH_SQ)
    rx, ry = x - ax, y - ay
    t = np.clip((rx * dx + ry * dy) / length_sq, 0.0, 1.0)
    return t, rx - t * dx, ry - t * dy


def segment_param(x: float, y: float, ax: float, ay: float, dx: float, dy: float, length_sq: float) -> float:
    """Clamped projection parameter t in [0, 1] of the point (x, y) on the segment from (ax, ay)
    along (dx, dy); `length_sq` is dx² + dy² (at least MIN_LENGTH_SQ), computed once by the caller."""
    t = ((x - ax) * dx + (y - ay) * dy) / length_sq
    return 0.0 if t < 0.0 else 1.0 if t > 1.0 else t


def segments_intersect(p: np.ndarray, q: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Whether segment p→q (shape (..., 2)) properly crosses segment a→b (shape (S, 2)).

    Broadcasts p, q of shape (P, 1, 2) against a, b of shape (1, S, 2). Touching at an
    end point counts as crossing, so a sight line that grazes a wall's end is blocked.
    """

    def cross(o: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        return (u[..., 0] - o[..., 0]) * (v[..., 1] - o[..., 1]) - (u[..., 1] - o[..., 1]) * (v[..., 0] - o[..., 0])

    d1 = cross(a, b, p)
    d2 = cross(a, b, q)
    d3 = cross(p, q, a)
    d4 = cross(p, q, b)
    return (d1 * d2 <= 0) & (d3 * d4 <= 0) & ~((d1 == 0) & (d2 == 0))
