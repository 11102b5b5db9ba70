"""The game protocol of `game.Game` for every board of a `BatchedBoardSim` at once.

Each board plays its own games: a hole, or `no_progress_seconds` without progress along the path,
moves its ball forward (`game.forward_point`) and adds the penalty to its clock; the goal or the
clock cap ends its game, and the board waits (held still, ignored) until the caller starts its
next one. The per-step bookkeeping is numpy over the boards; only the rare moves are per board.
"""

from __future__ import annotations

import numpy as np

from .batched import BatchedBoardSim
from .game import GameRules, forward_point
from .maze import Maze
from .physics import BoardState, PhysicsConfig
from .progress import PathProgress

HOLE, RESET, GOAL, CAPPED = 1, 2, 4, 8  # event bits of a step (the first three as game.Event)


class BatchedGame:
    """B boards each playing games under the protocol. Arrays are (B,) unless said otherwise."""

    def __init__(
        self, maze: Maze, n_boards: int, rules: GameRules | None = None, physics: PhysicsConfig | None = None,
        progress: PathProgress | None = None,
    ) -> None:
        self.maze = maze
        self.rules = rules or GameRules()
        self.sim = BatchedBoardSim(maze, n_boards, physics)
        self.progress = progress or PathProgress(maze)
        self.n = n_boards
        self.dt = self.sim.config.dt
        self._goal = np.array(maze.goal.centre, dtype=float)[:, None]
        self._goal_r2 = maze.goal.radius**2
        self._start_arc = self.progress.arc_length(*maze.start)
        self.playing = np.zeros(n_boards, dtype=bool)
        self.steps = np.zeros(n_boards, dtype=np.int64)
        self.hole_falls = np.zeros(n_boards, dtype=np.int64)
        self.resets = np.zeros(n_boards, dtype=np.int64)
        self.arc = np.zeros(n_boards)  # where each ball is along the path now (after any move)
        self.arc_end = np.zeros(n_boards)  # where the last step ended, before any move
        self._best = np.zeros(n_boards)
        self._last_progress = np.zeros(n_boards, dtype=np.int64)

    def start(self, boards: list[int]) -> None:
        """Begin a new game on these boards: ball at the start, at rest, board level, clock at 0."""
        if not boards:
            return
        self.sim.reset([BoardState(position=self.maze.start)] * len(boards), boards)
        b = np.asarray(boards, dtype=np.intp)
        self.playing[b] = True
        self.steps[b] = self.hole_falls[b] = self.resets[b] = self._last_progress[b] = 0
        self.arc[b] = self._best[b] = self._start_arc

    def states(self) -> np.ndarray:
        """(6, B) rows x, y, vx, vy, tilt x, tilt y (a copy)."""
        sim = self.sim
        return np.concatenate((sim.position.T, sim.velocity.T, sim.tilt.T))

    def clock(self) -> np.ndarray:
        """Game time with penalties, as `Game.clock`."""
        return self.steps * self.dt + self.rules.penalty_seconds * (self.hole_falls + self.resets)

    def step(self, commands: np.ndarray) -> np.ndarray:
        """One control step of every board (waiting boards hold their tilt); the events (B,) of the step."""
        rules = self.rules
        playing = self.playing
        idle = ~playing
        if idle.any():
            commands = np.where(idle[:, None], self.sim.tilt, commands)
        hole = self.sim.step(commands) >= 0
        self.steps += playing
        steps = self.steps
        pos = self.sim.position
        s = self.progress.arc_length_many(pos)
        self.arc_end = s
        gained = playing & (s >= self._best + rules.progress_step)
        self._best = np.where(gained, s, self._best)
        self._last_progress = np.where(gained, steps, self._last_progress)
        hole &= playing
        d = pos.T - self._goal
        goal = playing & ~hole & (d[0] * d[0] + d[1] * d[1] <= self._goal_r2)
        stuck = playing & ~hole & ~goal & ((steps - self._last_progress) * self.dt >= rules.no_progress_seconds)
        events = hole * HOLE + stuck * RESET + goal * GOAL
        self.hole_falls += hole
        self.resets += stuck
        self.arc = s.copy()
        for b in np.flatnonzero(hole | stuck).tolist():
            failed_at = max(s[b], self._best[b]) if stuck[b] else s[b]
            p = forward_point(self.maze, self.progress, failed_at + rules.advance_after_failure)
            self.sim.reset([BoardState(position=p)], [b])
            self.arc[b] = self.progress.arc_length(*p)
            self._best[b] = max(self._best[b], self.arc[b])
            self._last_progress[b] = steps[b]
        capped = playing & ~goal & (self.clock() >= rules.max_game_seconds - 1e-9)
        events += capped * CAPPED
        self.playing = playing & ~goal & ~capped
        return events
