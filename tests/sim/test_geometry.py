"""The projections of points onto segments: the array, per-axis and scalar forms agree, clamp
to the segment's ends, and treat a segment of zero length as a point."""

from __future__ import annotations

import numpy as np

from labyrinth_core.sim.geometry import (
    MIN_LENGTH_SQ,
    closest_on_segments,
    point_segment_distance,
    project_onto_segments,
    segment_offsets,
    segment_param,
)

RNG = np.random.default_rng(0)
POINTS = RNG.uniform(-0.1, 0.4, (50, 2))
A = RNG.uniform(0.0, 0.3, (7, 2))
B = np.vstack([RNG.uniform(0.0, 0.3, (6, 2)), A[6:]])  # the last segment is a point


def test_the_three_forms_agree():
    t, dist = project_onto_segments(POINTS, A, B)
    assert np.array_equal(point_segment_distance(POINTS, A, B), dist)
    d = B - A
    t_axis, ox, oy = segment_offsets(POINTS[:, 0:1], POINTS[:, 1:2], A[:, 0], A[:, 1], d[:, 0], d[:, 1])
    assert np.allclose(t_axis, t, atol=1e-12) and np.allclose(np.hypot(ox, oy), dist, atol=1e-12)
    for p, (x, y) in enumerate(POINTS.tolist()):
        for s in range(len(A)):
            (ax, ay), (dx, dy) = A[s].tolist(), d[s].tolist()
            assert segment_param(x, y, ax, ay, dx, dy, max(dx * dx + dy * dy, MIN_LENGTH_SQ)) == t_axis[p, s]


def test_projection_is_clamped_to_the_ends_and_a_point_segment_projects_onto_itself():
    t, closest = closest_on_segments(
        np.array([[-1.0, 0.0], [0.5, 1.0], [3.0, 0.0]]),
        np.array([[0.0, 0.0], [0.2, 0.2]]),
        np.array([[1.0, 0.0], [0.2, 0.2]]),
    )
    assert t[:, 0].tolist() == [0.0, 0.5, 1.0] and t[:, 1].tolist() == [0.0, 0.0, 0.0]
    assert closest[:, 0].tolist() == [[0.0, 0.0], [0.5, 0.0], [1.0, 0.0]]
    assert np.all(closest[:, 1] == [0.2, 0.2])
    assert point_segment_distance(np.array([[0.5, 1.0]]), np.zeros(2), np.array([1.0, 0.0]))[0, 0] == 1.0
