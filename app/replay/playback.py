"""Replaying a recorded game in a tab: a play head over the game's steps, with pause, speed and scrub."""

from __future__ import annotations

import threading
from dataclasses import dataclass

import numpy as np

from labyrinth_core.demos.gamefile import GameFile
from labyrinth_core.sim.game import Event

SPEEDS = (0.25, 0.5, 1.0, 2.0, 4.0)


@dataclass(frozen=True)
class ReplayFrame:
    step: int  # the row shown; -1 before the first step (the start state)
    time: float  # s of play at the play head
    clock: float  # game clock at the play head: play time plus penalties so far
    position: tuple[float, float]
    tilt: tuple[float, float]
    hole_falls: int
    resets: int


class Playback:
    def __init__(self, game: GameFile, speed: float = 1.0) -> None:
        self.game = game
        self.lock = threading.RLock()
        self.duration = float(game.time[-1])
        self.playing = False
        self.speed = speed
        self.head = 0.0  # s of play
        m = game.meta
        self._start_pos = m.start.position
        self._start_tilt = m.start.tilt
        ev = game.events.astype(np.int64)
        self._holes = np.cumsum((ev & int(Event.HOLE)) != 0)
        self._resets = np.cumsum((ev & int(Event.RESET)) != 0)
        self._penalty = m.rules.penalty_seconds

    def play(self) -> None:
        with self.lock:
            if self.head >= self.duration:
                self.head = 0.0  # play again from the start
            self.playing = True

    def pause(self) -> None:
        with self.lock:
            self.playing = False

    def seek(self, t: float) -> None:
        with self.lock:
            self.head = min(max(float(t), 0.0), self.duration)

    def set_speed(self, speed: float) -> None:
        if not speed > 0:
            raise ValueError(f"replay speed must be positive, got {speed}")
        with self.lock:
            self.speed = float(speed)

    def advance(self, wall_dt: float) -> bool:
        """Move the play head by `wall_dt` seconds of wall time; stops at the end. True if it moved."""
        with self.lock:
            if not self.playing:
                return False
            self.head = min(self.head + wall_dt * self.speed, self.duration)
            if self.head >= self.duration:
                self.playing = False
            return True

    def frame(self) -> ReplayFrame:
        with self.lock:
            t = self.head
        g = self.game
        # the last step whose time is <= t (rows are the state *after* each step)
        k = int(np.searchsorted(g.time, t + 1e-9, side="right")) - 1
        if k < 0:
            return ReplayFrame(-1, t, t, tuple(self._start_pos), tuple(self._start_tilt), 0, 0)
        holes, resets = int(self._holes[k]), int(self._resets[k])
        return ReplayFrame(
            k,
            t,
            t + self._penalty * (holes + resets),
            (float(g.position[k, 0]), float(g.position[k, 1])),
            (float(g.tilt[k, 0]), float(g.tilt[k, 1])),
            holes,
            resets,
        )
