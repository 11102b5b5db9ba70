"""The game protocol: the paper's simulation rules around the simulated board.

A game runs at the control rate from the start until the ball is in the goal region.
A fall into a hole, or 15 s without progress along the marked path, moves the ball forward
along the path past the place it failed (or past the farthest point it had reached, if that is
farther) and adds a 10 s penalty to the game clock. A game
is given up when its clock (penalties included) reaches the cap.

Recording convention: row k of a game's arrays is control step k. `command[k]` is the tilt
commanded in that step; `tilt`, `position`, `velocity` are the state *after* it, at
`time[k] = (k + 1) · dt`; `events[k]` are the events of that step (a bitmask of
`Event`). After a HOLE or RESET the ball is moved before the next step, so row k shows where
it failed and row k + 1 continues from where it was put.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import IntFlag
from typing import Protocol, runtime_checkable

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from .maze import Maze
from .physics import BoardSim, BoardState, PhysicsConfig
from .progress import PathProgress


class Event(IntFlag):
    HOLE = 1  # the ball fell into a hole (and was moved forward)
    RESET = 2  # no progress for too long (the ball was moved forward)
    GOAL = 4  # the ball reached the goal region


_HOLE, _RESET, _GOAL = int(Event.HOLE), int(Event.RESET), int(Event.GOAL)
_EVENTS = [Event(i) for i in range(8)]  # every combination, made once


class GameRules(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    no_progress_seconds: float = Field(15.0, gt=0)
    penalty_seconds: float = Field(10.0, ge=0)
    max_game_seconds: float = Field(180.0, gt=0, description="cap on the game clock, penalties included")
    progress_step: float = Field(0.005, gt=0, description="m along the path that counts as progress")
    advance_after_failure: float = Field(0.03, ge=0, description="m along the path past the failure point")


class GameResult(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    completed: bool
    time: float = Field(description="s on the game clock: play time plus penalties")
    play_time: float
    penalties: int
    hole_falls: int
    resets: int
    steps: int


@dataclass(frozen=True)
class Observation:
    """What a player sees: the ball, the board, and the time since the game began."""

    position: tuple[float, float]
    velocity: tuple[float, float]
    tilt: tuple[float, float]
    time: float

    def as_array(self) -> np.ndarray:
        return np.array([*self.position, *self.velocity, *self.tilt], dtype=float)


@runtime_checkable
class Policy(Protocol):
    """Anything that turns an observation into a tilt command (radians, board frame)."""

    def reset(self, seed: int | None = None) -> None: ...

    def act(self, obs: Observation) -> tuple[float, float]: ...


@dataclass
class GameRecording:
    """Per-step arrays of one game (see the module docstring for the convention)."""

    time: list[float] = field(default_factory=list)
    command: list[tuple[float, float]] = field(default_factory=list)
    tilt: list[tuple[float, float]] = field(default_factory=list)
    position: list[tuple[float, float]] = field(default_factory=list)
    velocity: list[tuple[float, float]] = field(default_factory=list)
    events: list[int] = field(default_factory=list)

    def arrays(self) -> dict[str, np.ndarray]:
        return {
            "time": np.array(self.time, dtype=np.float64),
            "command": np.array(self.command, dtype=np.float64).reshape(-1, 2),
            "tilt": np.array(self.tilt, dtype=np.float64).reshape(-1, 2),
            "position": np.array(self.position, dtype=np.float64).reshape(-1, 2),
            "velocity": np.array(self.velocity, dtype=np.float64).reshape(-1, 2),
            "events": np.array(self.events, dtype=np.uint8),
        }


class Game:
    """One game on one board, stepped by the caller (the CLI loop, the env, the browser)."""

    def __init__(
        self,
        maze: Maze,
        rules: GameRules | None = None,
        physics: PhysicsConfig | None = None,
        progress: PathProgress | None = None,
        record: bool = True,
    ) -> None:
        self.maze = maze
        self.rules = rules or GameRules()
        self.sim = BoardSim(maze, physics)
        self.progress = progress or PathProgress(maze)
        self.dt = self.sim.config.dt
        self._record = record
        self._goal_centre = maze.goal.centre
        self._goal_radius_sq = maze.goal.radius**2
        self.reset()

    def reset(self, start: BoardState | None = None) -> Observation:
        self.sim.reset(start)
        self.steps = 0
        self.hole_falls = 0
        self.resets = 0
        self.completed = False
        self.recording = GameRecording()
        x, y = self.sim.position
        self._best_s = self.last_arc_length = self.progress.arc_length(x, y)
        self._last_progress_step = 0
        return self.observation()

    @property
    def play_time(self) -> float:
        return self.steps * self.dt

    @property
    def clock(self) -> float:
        return self.play_time + self.rules.penalty_seconds * (self.hole_falls + self.resets)

    @property
    def done(self) -> bool:
        return self.completed or self.given_up

    @property
    def given_up(self) -> bool:
        # The clock, written out: this runs twice per control step.
        return not self.completed and (
            self.steps * self.dt + self.rules.penalty_seconds * (self.hole_falls + self.resets)
            >= self.rules.max_game_seconds - 1e-9
        )

    def observation(self) -> Observation:
        sim = self.sim
        return Observation(sim.position, sim.velocity, sim.tilt, self.steps * self.dt)

    def step(self, cmd_x: float, cmd_y: float) -> Event:
        """Advance one control step with the commanded tilt; returns this step's events."""
        if self.done:
            raise RuntimeError("the game is over; call reset()")
        if not (math.isfinite(cmd_x) and math.isfinite(cmd_y)):
            raise ValueError(f"tilt command must be finite, got ({cmd_x}, {cmd_y})")
        sim = self.sim
        rules = self.rules
        hole = sim.step(cmd_x, cmd_y)
        self.steps = steps = self.steps + 1
        x, y = pos = sim.position
        events = 0  # a plain int until the end: IntFlag arithmetic costs microseconds
        self.last_arc_length = s = self.progress.arc_length(x, y)  # where this step ended, before any move
        if s >= self._best_s + rules.progress_step:
            self._best_s = s
            self._last_progress_step = steps
        gx, gy = self._goal_centre
        if hole >= 0:
            events = _HOLE
            self.hole_falls += 1
        elif (x - gx) ** 2 + (y - gy) ** 2 <= self._goal_radius_sq:
            events = _GOAL
            self.completed = True
        elif (steps - self._last_progress_step) * self.dt >= rules.no_progress_seconds:
            events = _RESET
            self.resets += 1
        if self._record:
            rec = self.recording
            rec.time.append(steps * self.dt)
            rec.command.append((float(cmd_x), float(cmd_y)))
            rec.tilt.append(sim.tilt)
            rec.position.append(pos)
            rec.velocity.append(sim.velocity)
            rec.events.append(events)
        if events & (_HOLE | _RESET):
            # Forward of the farthest point reached, not only of the failure: a ball put back just past
            # a hole and rolling back into it would otherwise be put back on the same spot for ever
            # (seen: an agent fell 340 times into one hole); now every repeated failure moves it on.
            self._move_forward(max(s, self._best_s))
        return _EVENTS[events]

    def _move_forward(self, failed_at: float) -> None:
        """Put the ball at rest on the path past `failed_at`, clear of holes, board level."""
        pos = forward_point(self.maze, self.progress, failed_at + self.rules.advance_after_failure)
        self.sim.reset(BoardState(position=pos))
        self._best_s = max(self._best_s, self.progress.arc_length(*pos))
        self._last_progress_step = self.steps

    def result(self) -> GameResult:
        return GameResult(
            completed=self.completed,
            time=round(self.clock, 9),
            play_time=round(self.play_time, 9),
            penalties=self.hole_falls + self.resets,
            hole_falls=self.hole_falls,
            resets=self.resets,
            steps=self.steps,
        )


def forward_point(maze: Maze, progress: PathProgress, s: float) -> tuple[float, float]:
    """Where a failed ball is put: the first point on the path from arc length `s` on that is clear of holes."""
    clearance = maze.ball_radius + 0.002
    centres, radii = maze.hole_centres, maze.hole_radii
    while s < progress.length:
        p = np.array(progress.point_at(s))
        if len(centres) == 0 or np.all(np.linalg.norm(centres - p, axis=1) > radii + clearance):
            break
        s += 0.002
    return progress.point_at(s)


def run_game(
    maze: Maze,
    policy: Policy,
    seed: int | None = None,
    rules: GameRules | None = None,
    physics: PhysicsConfig | None = None,
    game: Game | None = None,
) -> Game:
    """Play one whole game with `policy`; returns the finished Game (result and recording)."""
    game = game or Game(maze, rules, physics)
    obs = game.reset()
    policy.reset(seed)
    step = game.step
    while not game.done:
        cx, cy = policy.act(obs)
        step(cx, cy)
        obs = game.observation()
    return game
