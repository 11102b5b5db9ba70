"""The game protocol of `game.Game` for every board of a `BatchedBoardSim` at once.

Each board plays its own games: a hole, or `no_progress_seconds` without progress along the path,
moves its ball forward (`game.forward_point`) and adds the penalty to its clock; the goal or the
clock cap ends its game, and the board waits (held still, ignored) until the caller starts its
next one. The bookkeeping after the physics (the clock, the arc length along the path, progress,
the hole, goal, no-progress and clock-cap tests) is one numba kernel over the boards, `_protocol`,
with the same arithmetic as `Game.step`; the rare moves are per board, in Python. The time limits
are kept as step counts (the first step at which `Game`'s float test would fire), so a step
without events costs a few integer comparisons.
"""

from __future__ import annotations

import math
from bisect import bisect_right

import numba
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


class _ArcTable:
    """`PathProgress.arc_length` as arrays for the kernels: per grid cell its segment's a, d, |d|² (at
    least MIN_LENGTH_SQ), start s0 and length (`rows`, (cells, 7)), and the grid (`geom`: cell,
    ny, and the last cell along x and y)."""

    def __init__(self, progress: PathProgress) -> None:
        seg = progress._table.ravel().astype(np.intp)
        a, d = progress._a[seg], progress._d[seg]
        self.rows = np.ascontiguousarray(
            np.stack(
                [a[:, 0], a[:, 1], d[:, 0], d[:, 1], progress._len_sq[seg], progress._s0[seg], progress._seg_len[seg]],
                axis=1,
            )
        )
        self.geom = np.array([progress.cell, progress._ny, progress._nx - 1, progress._ny - 1], dtype=np.float64)


@numba.njit(cache=True, nogil=True)
def arc_length(x: float, y: float, rows: np.ndarray, geom: np.ndarray) -> float:
    """`PathProgress.arc_length` of one point, the same arithmetic (`_ArcTable`'s arrays)."""
    cell = geom[0]
    cx = x / cell  # int(x / cell), clamped
    cy = y / cell
    cx = min(max(cx, 0.0), geom[2])
    cy = min(max(cy, 0.0), geom[3])
    k = int(cx) * int(geom[1]) + int(cy)
    t = (x - rows[k, 0]) * rows[k, 2] + (y - rows[k, 1]) * rows[k, 3]
    t = t / rows[k, 4]
    t = min(max(t, 0.0), 1.0)
    return t * rows[k, 6] + rows[k, 5]


@numba.njit(cache=True, nogil=True)
def _protocol(
    st, hole, playing, steps, arc, arc_end, best, best_next, stuck_at, cap_at, events, rows, geom, rules
) -> bool:
    """`Game.step`'s bookkeeping after the physics, for every board: the clock, the arc length, progress,
    and the events in `Game`'s order (a hole, else the goal, else no progress); CAPPED where the
    clock reached the cap without any of them (after a move, the caller tests the cap again).
    `rules`: the goal's x, y and radius², the progress step, the no-progress steps. Whether a
    board had an event (`events` is 0 elsewhere; waiting boards never have one)."""
    gx, gy, r2, progress_step = rules[0], rules[1], rules[2], rules[3]
    stuck_steps = int(rules[4])
    eventful = False
    for b in range(st.shape[1]):
        x = st[0, b]
        y = st[1, b]
        s = arc_length(x, y, rows, geom)
        arc[b] = s
        arc_end[b] = s
        ev = 0
        if playing[b]:
            steps[b] += 1
            if s >= best_next[b]:
                best[b] = s
                best_next[b] = s + progress_step
                stuck_at[b] = steps[b] + stuck_steps
            dx = x - gx
            dy = y - gy
            if hole[b] >= 0:
                ev = HOLE
            elif dx * dx + dy * dy <= r2:
                ev = GOAL
            elif steps[b] >= stuck_at[b]:
                ev = RESET
            elif steps[b] >= cap_at[b]:
                ev = CAPPED
            eventful = eventful or ev != 0
        events[b] = ev
    return eventful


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
        self._holes = [
            (cx, cy, r + clearance) for (cx, cy), r in zip(maze.hole_centres.tolist(), maze.hole_radii.tolist())
        ]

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
    """B boards each playing games under the protocol. Arrays are (B,) unless said otherwise; they are
    kept in place across steps (copy them to keep a snapshot), but for `playing`, which is a new
    array whenever a game ends."""

    def __init__(
        self,
        maze: Maze,
        n_boards: int,
        rules: GameRules | None = None,
        physics: PhysicsConfig | None = None,
        progress: PathProgress | None = None,
    ) -> None:
        self.maze = maze
        self.rules = rules = rules or GameRules()
        self.sim = BatchedBoardSim(maze, n_boards, physics)
        self.progress = progress or PathProgress(maze)
        self._arcs = _ArcTable(self.progress)
        self._forward_point = _ForwardPoint(maze, self.progress)
        self.n = n_boards
        self.dt = self.sim.config.dt
        self.max_tilt = self.sim.config.max_tilt
        self.tilt = self.sim.tilt  # (B, 2) view: the board's measured tilt, as a player sees it
        self._stuck_steps = _first_step(self.dt, rules.no_progress_seconds)
        (gx, gy), r = maze.goal.centre, maze.goal.radius
        self._rules = np.array([gx, gy, r**2, rules.progress_step, self._stuck_steps], dtype=np.float64)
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
        self.events = np.zeros(n_boards, dtype=np.int64)  # the last step's (what step returns)
        self.n_playing = 0  # boards playing a game (the count of `playing`)
        self.eventful = False  # whether the last step had an event (False: its events are all 0)

    def start(self, boards: list[int]) -> None:
        """Begin a new game on these boards: ball at the start, at rest, board level, clock at 0."""
        if not boards:
            return
        self.sim.reset([BoardState(position=self.maze.start)] * len(boards), boards)
        b = np.asarray(boards, dtype=np.intp)
        self.playing = self.playing.copy()  # a new array, as when a game ends
        self.playing[b] = True
        self.steps[b] = self.hole_falls[b] = self.resets[b] = 0
        self._stuck_at[b] = self._stuck_steps
        self._cap_at[b] = self._cap_step(0)
        self.arc[b] = self._best[b] = self._start_arc
        self._best_next[b] = self._start_arc + self.rules.progress_step
        self.n_playing = int(np.count_nonzero(self.playing))

    def stop(self, boards: list[int]) -> None:
        """End these boards' games where they are (no event, no result): they wait, held still, for `start`."""
        if not boards:
            return
        self.playing = self.playing.copy()  # a new array, as when a game ends
        self.playing[np.asarray(boards, dtype=np.intp)] = False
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
        """One control step of every board (waiting boards hold their tilt); the events (B,) of the step
        (`events`: valid until the next step)."""
        playing = self.playing
        sim = self.sim
        if self.n_playing != self.n:
            commands = np.where(playing[:, None], commands, sim.tilt)
        sim.step(commands)
        events = self.events
        self.eventful = _protocol(
            sim._st,
            sim.hole,
            playing,
            self.steps,
            self.arc,
            self.arc_end,
            self._best,
            self._best_next,
            self._stuck_at,
            self._cap_at,
            events,
            self._arcs.rows,
            self._arcs.geom,
            self._rules,
        )
        if not self.eventful:
            return events
        # Something happened somewhere: move failed balls forward (their clock takes the penalty,
        # which may reach the cap), and end the games that reached the goal or the cap.
        for b in np.flatnonzero(events & (HOLE | RESET)).tolist():
            hole = bool(events[b] & HOLE)
            # as Game: past the farthest point reached, if that is farther than the failure
            self._move_forward(b, max(float(self.arc_end[b]), float(self._best[b])))
            self.hole_falls[b] += hole
            self.resets[b] += not hole
            self._cap_at[b] = self._cap_step(int(self.hole_falls[b] + self.resets[b]))
            if self.steps[b] >= self._cap_at[b]:
                events[b] |= CAPPED
        ended = (events & (GOAL | CAPPED)) != 0
        if ended.any():
            self.playing = playing & ~ended
            self.n_playing = int(np.count_nonzero(self.playing))
        return events

    def _move_forward(self, b: int, failed_at: float) -> None:
        p = self._forward_point(failed_at + self.rules.advance_after_failure)
        self.sim.reset([BoardState(position=p)], [b])
        self.arc[b] = self.progress.arc_length(*p)
        self._best[b] = max(self._best[b], self.arc[b])
        self._best_next[b] = self._best[b] + self.rules.progress_step
        self._stuck_at[b] = self.steps[b] + self._stuck_steps
