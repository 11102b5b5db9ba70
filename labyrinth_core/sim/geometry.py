"""Small vectorised 2-D geometry helpers shared by the maze, the path and the segmenter."""

from __future__ import annotations

import numpy as np


def point_segment_distance(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from each point to each segment.

    points: (P, 2); a, b: (S, 2) segment ends. Returns (P, S).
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
    closest = a[None, :, :] + t[..., None] * d[None, :, :]
    return np.linalg.norm(points[:, None, :] - closest, axis=-1)


def project_onto_segments(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Clamped projection parameter t in [0, 1] and distance of each point to each segment.

    Returns (t, dist), both (P, S).
    """
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    d = b - a
    length_sq = np.einsum("ij,ij->i", d, d)
    rel = points[:, None, :] - a[None, :, :]
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(length_sq > 0, np.einsum("psk,sk->ps", rel, d) / length_sq, 0.0)
    t = np.clip(t, 0.0, 1.0)
    closest = a[None, :, :] + t[..., None] * d[None, :, :]
    return t, np.linalg.norm(points[:, None, :] - closest, axis=-1)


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
