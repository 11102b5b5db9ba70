"""The game protocol of `game.Game` for every board of a `BatchedBoardSim` at once.

Each board plays its own games: a hole, or `no_progress_seconds` without progress along the path,
moves its ball forward (`game.forward_point`) and adds the penalty to its clock; the goal or the
clock cap ends its game, and the board waits (held still, ignored) until the caller starts its
next one. The bookkeeping is numpy over the boards with the same arithmetic as `Game.step`; the
rare moves are per board. The time limits are kept as step counts (the first step at which
`Game`'s float test would fire), so a step without events costs a few integer comparisons.
"""

from __future__ import annotations

import math
from bisect import bisect_right

import numpy as np

from .batched import BatchedBoardSim
from .game import GameRules
from .maze import Maze
from .physics import BoardState, PhysicsConfig
from .progress import PathProgress

HOLE, RESET, GOAL, CAPPED = 1, 2, 4, 8  # event bits of a step (the first three as game.Event)


def _first_step(dt: float, seconds: float) -> int:
    """The least n with n·dt >= seconds, in floating point as `Game` computes it."""
    n = max(0, math.floor(seconds / dt) - 1)
    while n * dt < seconds:
        n += 1
    return n


class _ArcLengths:
    """`PathProgress.arc_length` of B positions at once, the same arithmetic on gathered segment rows.

    The segment table is laid out (8, cells), so that a gather gives one contiguous row per
    quantity; the intermediate arrays are buffers kept between calls. Its last row flags the
    cells that may hold a point of the goal region (`near_goal`, after a call), so that the
    exact goal test is needed only when a ball is in one."""

    def __init__(self, progress: PathProgress, n: int, goal: tuple[float, float], goal_radius: float) -> None:
        self.cell = progress.cell
        self.ny = progress._ny
        self._top = np.array([[progress._nx - 1], [progress._ny - 1]], dtype=float)
        seg = progress._table.ravel().astype(np.intp)
        a, d = progress._a[seg], progress._d[seg]
        near = _near_disc_table(progress.cell, progress._nx, progress._ny, goal, goal_radius).ravel()
        self.rows = np.ascontiguousarray(np.stack([a[:, 0], a[:, 1], d[:, 0], d[:, 1], progress._len_sq[seg],
                                                   progress._s0[seg], progress._seg_len[seg], near]))  # (8, cells)
        self._c = np.empty((2, n))
        self._ij = np.empty((2, n), dtype=np.intp)
        self._i = np.empty(n, dtype=np.intp)
        self._seg = np.empty((8, n))
        self.near_goal = self._seg[7]  # 1.0 where the ball's cell may hold a point of the goal
        self._w = np.empty(n)

    def __call__(self, xy: np.ndarray) -> np.ndarray:
        """xy: (2, B) rows x and y; a new array (B,)."""
        c = np.divide(xy, self.cell, out=self._c)  # int(x / cell), clamped, as arc_length
        np.maximum(c, 0.0, out=c)
        np.minimum(c, self._top, out=c)
        ij = self._ij
        np.copyto(ij, c, casting="unsafe")  # truncation, as astype
        i = np.multiply(ij[0], self.ny, out=self._i)
        i += ij[1]
        seg = self.rows.take(i, axis=1, out=self._seg)
        x, y = xy
        t = x - seg[0]
        t *= seg[2]
        w = np.subtract(y, seg[1], out=self._w)
        w *= seg[3]
        t += w
        t /= seg[4]
        np.maximum(t, 0.0, out=t)
        np.minimum(t, 1.0, out=t)
        t *= seg[6]
        t += seg[5]
        return t


class _ForwardPoint:
    """`game.forward_point` (where a failed ball is put: the first point on the path from arc length s
    on that is clear of holes) on Python floats: `PathProgress.point_at` with bisect, and the
    clearance test with the same differences, squares, sum and square root as its
    `np.linalg.norm` over the holes; ≈ 2 µs a point instead of ≈ 12 µs of numpy calls on tiny
    arrays (a move tests 1 to ~30 points)."""

    def __init__(self, maze: Maze, progress: PathProgress) -> None:
        self.length = progress.length
        self._s0 = progress._s0.tolist()
        self._seg = list(zip(progress._seg_len.tolist(), progress._a.tolist(), progress._d.tolist()))
        clearance = maze.ball_radius + 0.002
        self._holes = [(cx, cy, r + clearance)
                       for (cx, cy), r in zip(maze.hole_centres.tolist(), maze.hole_radii.tolist())]

    def point_at(self, s: float) -> tuple[float, float]:
        """`PathProgress.point_at`."""
        s = min(max(s, 0.0), self.length)
        k = min(max(bisect_right(self._s0, s) - 1, 0), len(self._seg) - 1)
        seg_len, (ax, ay), (dx, dy) = self._seg[k]
        t = min((s - self._s0[k]) / seg_len if seg_len > 0 else 0.0, 1.0)
        return ax + t * dx, ay + t * dy

    def __call__(self, s: float) -> tuple[float, float]:
        point_at, holes, sqrt = self.point_at, self._holes, math.sqrt
        while s < self.length:
            px, py = point_at(s)
            if all(sqrt((cx - px) * (cx - px) + (cy - py) * (cy - py)) > limit for cx, cy, limit in holes):
                break
            s += 0.002
        return point_at(s)


class BatchedGame:
    """B boards each playing games under the protocol. Arrays are (B,) unless said otherwise."""

    def __init__(
        self, maze: Maze, n_boards: int, rules: GameRules | None = None, physics: PhysicsConfig | None = None,
        progress: PathProgress | None = None,
    ) -> None:
        self.maze = maze
        self.rules = rules = rules or GameRules()
        self.sim = BatchedBoardSim(maze, n_boards, physics)
        self.progress = progress or PathProgress(maze)
        self._arc_of = _ArcLengths(self.progress, n_boards, maze.goal.centre, maze.goal.radius)
        self._forward_point = _ForwardPoint(maze, self.progress)
        self.n = n_boards
        self.dt = self.sim.config.dt
        self.max_tilt = self.sim.config.max_tilt
        self.tilt = self.sim.tilt  # (B, 2) view: the board's measured tilt, as a player sees it
        self._stuck_steps = _first_step(self.dt, rules.no_progress_seconds)
        self._goal = maze.goal.centre
        self._goal_r2 = maze.goal.radius**2
        self._start_arc = self.progress.arc_length(*maze.start)
        self.playing = np.zeros(n_boards, dtype=bool)
        self.steps = np.zeros(n_boards, dtype=np.int64)
        self.hole_falls = np.zeros(n_boards, dtype=np.int64)
        self.resets = np.zeros(n_boards, dtype=np.int64)
        self.arc = np.zeros(n_boards)  # where each ball is along the path now (after any move)
        self.arc_end = np.zeros(n_boards)  # where the last step ended, before any move
        self._best = np.zeros(n_boards)
        self._best_next = np.zeros(n_boards)  # _best + progress_step: the arc length that counts as progress
        self._stuck_at = np.zeros(n_boards, dtype=np.int64)  # the step at which no progress resets the ball
        self._cap_at = np.zeros(n_boards, dtype=np.int64)  # the step at which the clock reaches the cap
        self._xy = self.sim.position.T  # (2, B) view
        self.n_playing = 0  # boards playing a game (the count of `playing`)
        self.eventful = False  # whether the last step may have had an event (False: its events are all 0)
        # Buffers of step(): the goal's distance, and the goal / no-progress / clock-cap tests, one row each.
        self._d = np.empty((2, n_boards))
        self._dist = np.empty(n_boards)
        self._gained = np.empty(n_boards, dtype=bool)
        self._tests = np.empty((3, n_boards), dtype=bool)

    def start(self, boards: list[int]) -> None:
        """Begin a new game on these boards: ball at the start, at rest, board level, clock at 0."""
        if not boards:
            return
        self.sim.reset([BoardState(position=self.maze.start)] * len(boards), boards)
        b = np.asarray(boards, dtype=np.intp)
        self.playing[b] = True
        self.steps[b] = self.hole_falls[b] = self.resets[b] = 0
        self._stuck_at[b] = self._stuck_steps
        self._cap_at[b] = self._cap_step(0)
        self.arc[b] = self._best[b] = self._start_arc
        self._best_next[b] = self._start_arc + self.rules.progress_step
        self.n_playing = int(np.count_nonzero(self.playing))

    def _cap_step(self, penalties: int) -> int:
        """The first step count at which the clock with these penalties reaches the cap (as `Game.given_up`)."""
        r = self.rules
        n = max(0, math.floor((r.max_game_seconds - r.penalty_seconds * penalties) / self.dt) - 1)
        while n * self.dt + r.penalty_seconds * penalties < r.max_game_seconds - 1e-9:
            n += 1
        return n

    def states(self) -> np.ndarray:
        """(6, B) rows x, y, vx, vy, tilt x, tilt y (a copy)."""
        sim = self.sim
        return np.concatenate((sim.position.T, sim.velocity.T, sim.tilt.T))

    def clock(self) -> np.ndarray:
        """Game time with penalties, as `Game.clock`."""
        return self.steps * self.dt + self.rules.penalty_seconds * (self.hole_falls + self.resets)

    def step(self, commands: np.ndarray) -> np.ndarray:
        """One control step of every board (waiting boards hold their tilt); the events (B,) of the step."""
        playing = self.playing
        all_playing = self.n_playing == self.n
        if not all_playing:
            commands = np.where(playing[:, None], commands, self.sim.tilt)
        self.sim.step(commands)
        self.steps += playing
        steps = self.steps
        x, y = self._xy
        s = self._arc_of(self._xy)
        self.arc_end = s
        gained = np.greater_equal(s, self._best_next, out=self._gained)
        if not all_playing:
            gained &= playing
        if np.count_nonzero(gained):  # count_nonzero: far cheaper than .any() on small arrays
            np.copyto(self._best, s, where=gained)
            np.add(self._best, self.rules.progress_step, out=self._best_next)
            np.copyto(self._stuck_at, steps + self._stuck_steps, where=gained)
        tests = self._tests  # rows: the goal, no progress, the clock cap
        if np.count_nonzero(self._arc_of.near_goal):  # else no ball can be in the goal
            gx, gy = self._goal
            d = self._d
            np.subtract(x, gx, out=d[0])
            np.subtract(y, gy, out=d[1])
            np.multiply(d, d, out=d)
            np.less_equal(np.add(d[0], d[1], out=self._dist), self._goal_r2, out=tests[0])
        else:
            tests[0] = False
        np.greater_equal(steps, self._stuck_at, out=tests[1])
        np.greater_equal(steps, self._cap_at, out=tests[2])
        fallen = self.sim.n_fallen > 0
        if not all_playing:  # a waiting board's ball may lie in a hole or the goal: not an event
            tests &= playing
        self.arc = s
        self.eventful = bool(np.count_nonzero(tests)) or (fallen and bool(np.count_nonzero(self.sim.hole[playing] >= 0)))
        if not self.eventful:
            return np.zeros(self.n, dtype=np.int64)
        # Something happened somewhere: the rules in Game's order (a hole, else the goal, else no progress).
        goal, stuck = tests[0].copy(), tests[1].copy()
        hole = self.sim.hole >= 0
        if not all_playing:
            hole &= playing
        goal &= ~hole
        stuck &= ~hole & ~goal
        events = hole * HOLE + stuck * RESET + goal * GOAL
        self.arc = s.copy()
        for b in np.flatnonzero(hole | stuck).tolist():
            self._move_forward(b, max(s[b], self._best[b]))  # as Game: past the farthest point reached
            self.hole_falls[b] += hole[b]
            self.resets[b] += stuck[b]
            self._cap_at[b] = self._cap_step(int(self.hole_falls[b] + self.resets[b]))
        capped = playing & ~goal & (steps >= self._cap_at)  # penalties just added count
        events += capped * CAPPED
        self.playing = playing & ~goal & ~capped
        self.n_playing = int(np.count_nonzero(self.playing))
        return events

    def _move_forward(self, b: int, failed_at: float) -> None:
        p = self._forward_point(failed_at + self.rules.advance_after_failure)
        self.sim.reset([BoardState(position=p)], [b])
        self.arc[b] = self.progress.arc_length(*p)
        self._best[b] = max(self._best[b], self.arc[b])
        self._best_next[b] = self._best[b] + self.rules.progress_step
        self._stuck_at[b] = self.steps[b] + self._stuck_steps


def _near_disc_table(cell: float, nx: int, ny: int, centre: tuple[float, float], radius: float) -> np.ndarray:
    """(nx, ny) floats: 1.0 where a point of the cell (i·cell, j·cell) + [0, cell)² may lie in the disc, else 0.0.

    Conservative: cells are widened by a margin for rounding, and the outermost ring of cells
    (where positions off the grid are clamped to) is always 1.0."""
    margin = 1e-6
    x0 = np.arange(nx)[:, None] * cell - margin
    y0 = np.arange(ny)[None, :] * cell - margin
    x1, y1 = x0 + cell + 2 * margin, y0 + cell + 2 * margin
    cx, cy = centre
    dx = np.maximum(np.maximum(x0 - cx, cx - x1), 0.0)  # distance from the centre to the cell
    dy = np.maximum(np.maximum(y0 - cy, cy - y1), 0.0)
    near = dx * dx + dy * dy <= (radius + margin) ** 2
    near[0, :] = near[-1, :] = near[:, 0] = near[:, -1] = True
    return near.astype(float)
