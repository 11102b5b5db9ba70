"""Can the ball get along the marked path? A free-space flood fill of ball-centre positions.

A ball-centre position is free when the ball touches no wall (its centre is at least the
ball radius plus half the wall's thickness from the wall's segment), stays inside the frame,
and is not over a hole (the ball falls when its centre is inside a hole's radius). The path
is checked a stretch at a time (4 cm stretches, each starting 1 cm after the last): the free
cells of a 1 mm grid within a corridor of the stretch (2 cm) are split into 4-connected
regions, and each point of the stretch is in the region nearest to it. Going as far along the
stretch as the first point's region reaches, any jump to another region is a blockage; a
region the path enters and leaves again (a pocket beside it) needs no jump. Keeping to the
stretch's own corridor means a way round through another part of the board, or a short cut
to a later part of the path, does not hide a blockage on the path itself. Each blockage
comes with the obstacles that pinch it and the room they leave.

Grid resolution: a passage with less than about one cell (1 mm) of room for the ball centre
(a gap less than ~1 mm wider than the ball) may count as blocked. That is deliberate: the
ball needs some room to get through in play.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from pydantic import BaseModel, ConfigDict
from scipy import ndimage

from .geometry import closest_on_segments, point_segment_distance, segment_offsets, segments_intersect
from .maze import Maze

DEFAULT_CELL = 0.001
DEFAULT_CORRIDOR = 0.02
_SAMPLE = 0.0005  # spacing of the points walked along the path (m)
_SAME = 0.005  # blockages found this close together (m along the path) are one


class Pinch(BaseModel):
    """Two obstacles the ball has to pass between, and how much room its centre has there."""

    model_config = ConfigDict(frozen=True)

    between: tuple[str, str]  # "walls[i]", "holes[j]" or "frame"
    room: float  # m left for the ball centre (< 0: the ball does not fit at all)

    def describe(self) -> str:
        return f"{self.between[0]} and {self.between[1]} leave {self.room * 1000:+.1f} mm for the ball centre"


class Blockage(BaseModel):
    """A place on the marked path that the ball cannot get past."""

    model_config = ConfigDict(frozen=True)

    arc: float  # m along the marked path
    at: tuple[float, float]  # the path point there (m)
    obstacles: list[str]  # what comes within a few mm of a ball centre there, closest first
    pinches: list[Pinch]  # pairs of those across the path with (almost) no room between them, most room first

    def describe(self) -> str:
        where = f"({self.at[0]:.4f}, {self.at[1]:.4f}) m, {self.arc:.3f} m along the path"
        if not self.pinches:
            return f"blocked at {where} by {', '.join(self.obstacles) or 'nothing the check can name'}"
        return f"blocked at {where}: " + "; ".join(p.describe() for p in self.pinches)


def _grid(maze: Maze, cell: float) -> tuple[np.ndarray, np.ndarray]:
    width, height = maze.field_size
    return (np.arange(int(round(width / cell))) + 0.5) * cell, (np.arange(int(round(height / cell))) + 0.5) * cell


def _mark_near_segments(
    mask: np.ndarray, xs: np.ndarray, ys: np.ndarray, a: np.ndarray, b: np.ndarray, reach: np.ndarray, strict: bool
) -> None:
    """Set mask where a cell centre is within reach[k] of segment a[k]-b[k] (< if strict), one bounding box at a time."""
    cell = xs[1] - xs[0]
    for (ax, ay), (bx, by), d in zip(a, b, reach):
        i0, i1 = np.searchsorted(xs, [min(ax, bx) - d - cell, max(ax, bx) + d + cell])
        j0, j1 = np.searchsorted(ys, [min(ay, by) - d - cell, max(ay, by) + d + cell])
        if i0 >= i1 or j0 >= j1:
            continue
        gx, gy = np.meshgrid(xs[i0:i1], ys[j0:j1], indexing="ij")
        dist = point_segment_distance(np.stack([gx.ravel(), gy.ravel()], 1), np.array([[ax, ay]]), np.array([[bx, by]]))
        hit = (dist[:, 0] < d) if strict else (dist[:, 0] <= d)
        mask[i0:i1, j0:j1] |= hit.reshape(gx.shape)


def free_space(
    maze: Maze, cell: float = DEFAULT_CELL, margin: float = 0.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Grid cell centres xs (nx,), ys (ny,) and which cells are free ball-centre positions (nx, ny).

    margin: keep the ball this much (m) further from everything, i.e. every gap has to be
    `margin` wider than the ball (half from each side)."""
    width, height = maze.field_size
    r = maze.ball_radius + margin / 2
    xs, ys = _grid(maze, cell)
    blocked = np.zeros((len(xs), len(ys)), dtype=bool)
    blocked |= ((xs < r) | (xs > width - r))[:, None]
    blocked |= ((ys < r) | (ys > height - r))[None, :]
    if maze.walls:
        _mark_near_segments(blocked, xs, ys, maze.wall_a, maze.wall_b, maze.wall_thickness / 2 + r, strict=True)
    if maze.holes:
        _mark_near_segments(
            blocked, xs, ys, maze.hole_centres, maze.hole_centres, maze.hole_radii + margin / 2, strict=True
        )
    return xs, ys, ~blocked


def _obstacle_room(maze: Maze, points: np.ndarray) -> dict[str, np.ndarray]:
    """For each obstacle, how far each point is from where a ball centre may be (< 0: inside)."""
    r = maze.ball_radius
    width, height = maze.field_size
    out: dict[str, np.ndarray] = {}
    if maze.walls:
        room = point_segment_distance(points, maze.wall_a, maze.wall_b) - maze.wall_thickness / 2 - r
        out.update({f"walls[{i}]": room[:, i] for i in range(len(maze.walls))})
    if maze.holes:
        room = np.linalg.norm(points[:, None, :] - maze.hole_centres[None], axis=-1) - maze.hole_radii
        out.update({f"holes[{j}]": room[:, j] for j in range(len(maze.holes))})
    x, y = points[:, 0], points[:, 1]
    out["frame"] = np.minimum.reduce([x - r, width - r - x, y - r, height - r - y])
    return out


def _segment_distance(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray) -> float:
    """Distance between segments a-b and c-d (0 if they cross)."""
    if segments_intersect(a[None, None], b[None, None], c[None], d[None]).any():
        return 0.0
    return float(
        min(point_segment_distance(p, q0, q1)[0, 0] for p, q0, q1 in ((a, c, d), (b, c, d), (c, a, b), (d, a, b)))
    )


def _shape(maze: Maze, label: str, near: tuple[float, float]) -> tuple[np.ndarray, np.ndarray, float]:
    """An obstacle as a segment (a point for a hole) and how far from it a ball centre must
    stay. The frame is its side nearest to `near`."""
    r = maze.ball_radius
    width, height = maze.field_size
    if label == "frame":
        x, y = near
        sides = {
            x: ((0, 0), (0, height)),
            width - x: ((width, 0), (width, height)),
            y: ((0, 0), (width, 0)),
            height - y: ((0, height), (width, height)),
        }
        a, b = sides[min(sides)]
        return np.array(a, float), np.array(b, float), r
    kind, index = label.rstrip("]").split("[")
    if kind == "walls":
        w = maze.walls[int(index)]
        return np.array(w.a, float), np.array(w.b, float), w.thickness / 2 + r
    h = maze.holes[int(index)]
    return np.array(h.centre, float), np.array(h.centre, float), h.radius


def pair_room(maze: Maze, u: str, v: str, near: tuple[float, float]) -> float | None:
    """Room (m) for the ball centre between two obstacles (< 0: the ball does not fit), or None
    when the two are walls that meet (one wall, no passage between them). The frame is
    measured at its side nearest to `near`.

    Between two walls the ball needs its diameter across; between a wall and a hole its
    radius from the wall and the hole's radius from the hole's centre."""
    r = maze.ball_radius
    (a1, b1, k1), (a2, b2, k2) = _shape(maze, u, near), _shape(maze, v, near)
    dist = _segment_distance(a1, b1, a2, b2)
    if not u.startswith("holes") and not v.startswith("holes") and dist <= (k1 - r) + (k2 - r):
        return None
    return dist - k1 - k2


def _direction(maze: Maze, label: str, at: np.ndarray) -> np.ndarray:
    """Unit vector from `at` to the nearest point of an obstacle (zero if `at` is on it)."""
    a, b, _ = _shape(maze, label, (float(at[0]), float(at[1])))
    v = closest_on_segments(at, a, b)[1][0, 0] - at
    n = float(np.linalg.norm(v))
    return v / n if n > 1e-12 else v


def _points_along(path: np.ndarray, arcs: np.ndarray) -> np.ndarray:
    """The points at arc lengths `arcs` (m, clamped) along the polyline `path`."""
    seg = np.diff(path, axis=0)
    seg_len = np.linalg.norm(seg, axis=1)
    arc0 = np.concatenate([[0.0], np.cumsum(seg_len)])
    arcs = np.clip(arcs, 0.0, arc0[-1])
    k = np.clip(np.searchsorted(arc0, arcs, side="right") - 1, 0, len(seg) - 1)
    t = np.where(seg_len[k] > 0, (arcs - arc0[k]) / np.where(seg_len[k] > 0, seg_len[k], 1.0), 0.0)
    return path[k] + np.clip(t, 0.0, 1.0)[:, None] * seg[k]


def passage_blockages(
    maze: Maze, cell: float = DEFAULT_CELL, corridor: float = DEFAULT_CORRIDOR, margin: float = 0.0
) -> list[Blockage]:
    """Where, along the marked path, the ball cannot get through (empty: the maze is passable).

    cell: grid spacing (m). corridor: how far (m) from the stretch of path it is following the
    ball may stray. margin: demand gaps this much (m) wider than the ball (finds tight spots).
    """
    xs, ys, free = free_space(maze, cell, margin)
    path = maze.path_points
    length = maze.path_length
    arcs = np.linspace(0.0, length, max(2, int(length / _SAMPLE) + 1))
    vertex_arcs = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
    span = 2 * corridor  # each window is this long and starts a quarter of it after the last
    starts = np.append(np.arange(0.0, max(length - span, 0.0), span / 4), max(length - span, 0.0))
    jumps: list[float] = []
    for a in starts:
        b = min(a + span, length)
        inside = np.nonzero((arcs >= a) & (arcs <= b))[0]
        # The stretch of path as a polyline: its ends and the path's corners between them.
        knots = np.concatenate([[a], vertex_arcs[(vertex_arcs > a) & (vertex_arcs < b)], [b]])
        jumps += _window_jumps(
            free, xs, ys, cell, _points_along(path, knots), arcs[inside], _points_along(path, arcs[inside]), corridor
        )
    # Overlapping windows see the same blockage: one blockage per cluster of jumps.
    blockages: list[Blockage] = []
    cluster: list[float] = []
    for arc in sorted(jumps) + [math.inf]:
        if cluster and arc - cluster[-1] > _SAME:
            blockages.append(_blockage(maze, float(np.median(cluster)), cell + margin))
            cluster = []
        cluster.append(arc)
    return blockages


def _near_polyline(cx: np.ndarray, cy: np.ndarray, knots: np.ndarray, reach: float) -> np.ndarray:
    """(len(cx), len(cy)): which grid points are within `reach` of the polyline through `knots`."""
    gx, gy = cx[:, None], cy[None, :]
    near = np.zeros((len(cx), len(cy)), dtype=bool)
    for (ax, ay), (bx, by) in zip(knots[:-1], knots[1:]):
        _, ox, oy = segment_offsets(gx, gy, ax, ay, bx - ax, by - ay)
        near |= ox**2 + oy**2 <= reach * reach
    return near


def _window_jumps(
    free: np.ndarray,
    xs: np.ndarray,
    ys: np.ndarray,
    cell: float,
    knots: np.ndarray,
    arcs: np.ndarray,
    samples: np.ndarray,
    corridor: float,
) -> list[float]:
    """Blockages (as arc lengths) on one stretch of path: within `corridor` of the stretch,
    each path point is in the free region nearest to it; going as far as the start's region
    reaches along the stretch and jumping on from there, every jump is a blockage."""
    lo = np.searchsorted(xs, knots[:, 0].min() - corridor), np.searchsorted(ys, knots[:, 1].min() - corridor)
    hi = np.searchsorted(xs, knots[:, 0].max() + corridor), np.searchsorted(ys, knots[:, 1].max() + corridor)
    cx, cy = xs[lo[0] : hi[0]], ys[lo[1] : hi[1]]
    if len(cx) == 0 or len(cy) == 0:
        return [float(np.median(arcs))]
    allowed = free[lo[0] : hi[0], lo[1] : hi[1]] & _near_polyline(cx, cy, knots, corridor)
    labels, count = ndimage.label(allowed)  # 4-connected: never squeezing between diagonal cells
    if count == 0:
        return [float(np.median(arcs))]
    _, (ni, nj) = ndimage.distance_transform_edt(~allowed, return_indices=True)
    ci = np.clip(np.round((samples[:, 0] - cx[0]) / cell).astype(int), 0, len(cx) - 1)
    cj = np.clip(np.round((samples[:, 1] - cy[0]) / cell).astype(int), 0, len(cy) - 1)
    region = labels[ni[ci, cj], nj[ci, cj]]
    if region[0] == region[-1]:
        return []
    # Regions the path enters and leaves again (a pocket beside it) need no jump.
    last = {int(c): int(i) for i, c in enumerate(region)}
    found = []
    i = 0
    while True:
        i = last[int(region[i])]
        if i >= len(region) - 1:
            return found
        found.append(float(arcs[i] + arcs[i + 1]) / 2)
        i += 1


def _blockage(maze: Maze, arc: float, tight: float) -> Blockage:
    """Name what blocks the path at `arc`: the obstacles close to it, and the pairs of them
    across the path that leave less than `tight` for the ball centre."""
    at = _points_along(maze.path_points, np.array([arc]))[0]
    room = _obstacle_room(maze, _points_along(maze.path_points, np.linspace(arc - 0.006, arc + 0.006, 50)))
    close = {label: float(v.min()) for label, v in room.items() if v.min() < 0.003 + tight}
    obstacles = sorted(close, key=lambda o: (close[o], o))
    # A pinch is a pair on opposite sides of the blocked point (a wall and a hole on the same
    # side close nothing off).
    toward = {o: _direction(maze, o, at) for o in obstacles}
    pinches = []
    for u, v in itertools.combinations(obstacles, 2):
        if float(np.dot(toward[u], toward[v])) >= 0 and toward[u].any() and toward[v].any():
            continue
        gap = pair_room(maze, u, v, (float(at[0]), float(at[1])))
        if gap is not None and gap < tight:
            pinches.append(Pinch(between=(u, v), room=round(gap, 5)))
    pinches.sort(key=lambda p: -p.room)  # the one closest to letting the ball by (the one to widen) first
    return Blockage(
        arc=round(arc, 4), at=(round(float(at[0]), 4), round(float(at[1]), 4)), obstacles=obstacles, pinches=pinches
    )
