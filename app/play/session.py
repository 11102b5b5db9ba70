"""One browser tab's own game: the game protocol paced by the wall clock, commanded by the latest tilt.

No viser here: the tab's loop calls `catch_up(now)` about 60 times a second and draws
`snapshot()`; the GUI and the drag handler call `set_command`, `start`, `pause`, ... from
other threads, so every public method takes the session's lock.
"""

from __future__ import annotations

import math
import re
import threading
from dataclasses import dataclass
from enum import Enum

from app.mazes import shared_progress
from app.pacing import WallClockPacer
from labyrinth_core.errors import LabyrinthError
from labyrinth_core.sim.game import Event, Game, GameResult, GameRules
from labyrinth_core.sim.maze import Maze
from labyrinth_core.sim.notices import PLAYER, Notice, game_notices
from labyrinth_core.sim.physics import PhysicsConfig

MAX_NAME_LENGTH = 40  # what the game file's `human:` player pattern allows
_NAME_CHARS = re.compile(r"^[A-Za-z0-9 _.\-]+$")


class PlayerNameError(LabyrinthError):
    """A player name that cannot be saved."""


def player_id(name: str) -> str:
    """The game file's player field for a person's name; raises PlayerNameError with the reason."""
    name = " ".join(name.split())  # trim, and collapse runs of white space
    if not name:
        raise PlayerNameError("enter a player name to save the game")
    if len(name) > MAX_NAME_LENGTH:
        raise PlayerNameError(f"the player name is {len(name):,} characters long; use at most {MAX_NAME_LENGTH}")
    if not _NAME_CHARS.match(name):
        bad = sorted({c for c in name if not _NAME_CHARS.match(c)})
        shown = " ".join(f"'{c}'" if c.isprintable() else repr(c) for c in bad[:5])
        raise PlayerNameError(f"the player name may use letters, digits, spaces, '_', '.' and '-' only (not {shown})")
    if not any(c.isalnum() for c in name):
        raise PlayerNameError("the player name needs at least one letter or digit")
    return f"human:{name}"


class Phase(str, Enum):
    READY = "ready"  # a fresh game, clock at zero, waiting for Start or a drag
    RUNNING = "running"
    PAUSED = "paused"
    FINISHED = "finished"  # at the goal or given up: save or discard


@dataclass(frozen=True)
class Snapshot:
    phase: Phase
    position: tuple[float, float]
    tilt: tuple[float, float]
    command: tuple[float, float]
    clock: float
    play_time: float
    hole_falls: int
    resets: int
    steps: int


class PlaySession:
    def __init__(self, maze: Maze, rules: GameRules | None = None, physics: PhysicsConfig | None = None) -> None:
        self.lock = threading.RLock()
        self.generation = 0  # counts new games: lets a held drag notice that the board was reset under it
        self._rules = rules
        self._physics = physics
        self._pacer = WallClockPacer()
        self.load_maze(maze)

    # --- set-up -----------------------------------------------------------------------
    def load_maze(self, maze: Maze) -> None:
        """Switch to another maze: a fresh game on it (an unsaved game is dropped).

        The new game (its simulator and progress table) is built first: if that fails, the
        session is left as it was, game and all."""
        game = Game(maze, self._rules, self._physics, progress=shared_progress(maze))
        with self.lock:
            self.maze = maze
            self.game = game
            self.max_tilt = self.game.sim.config.max_tilt
            self._new_game()

    def _new_game(self) -> None:
        self.generation += 1
        self.game.reset()
        self.phase = Phase.READY
        self.command = (0.0, 0.0)
        self._pacer.clear()

    # --- commands from the page ---------------------------------------------------------
    def set_command(self, cx: float, cy: float) -> tuple[float, float]:
        """The newest tilt command (clamped to the board's limits); used by every step until the next."""
        if not (math.isfinite(cx) and math.isfinite(cy)):
            raise ValueError(f"tilt command must be finite, got ({cx}, {cy})")
        m = self.max_tilt
        with self.lock:
            self.command = (min(max(float(cx), -m), m), min(max(float(cy), -m), m))
            return self.command

    def level(self) -> None:
        self.set_command(0.0, 0.0)

    def start(self, now: float) -> bool:
        """Start a ready game or resume a paused one; False if there is nothing to start."""
        with self.lock:
            if self.phase not in (Phase.READY, Phase.PAUSED):
                return False
            self.phase = Phase.RUNNING
            self._anchor(now)
            return True

    def pause(self) -> bool:
        with self.lock:
            if self.phase is not Phase.RUNNING:
                return False
            self.phase = Phase.PAUSED
            return True

    def reset(self) -> None:
        """A fresh game on the same maze; the current one (if unsaved) is dropped."""
        with self.lock:
            self._new_game()

    # --- the clock ---------------------------------------------------------------------
    def _anchor(self, now: float) -> None:
        self._pacer.anchor(now, self.game.steps)

    def catch_up(self, now: float) -> list[Notice]:
        """Step the game until its play time matches the wall clock since Start (minus pauses)."""
        with self.lock:
            if self.phase is not Phase.RUNNING:
                return []
            return self.advance(self._pacer.due(now, self.game.steps, self.game.dt))

    def advance(self, steps: int) -> list[Notice]:
        """Run `steps` control steps on the latest command (only while running)."""
        notices: list[Notice] = []
        with self.lock:
            game = self.game
            for _ in range(steps):
                if self.phase is not Phase.RUNNING:
                    break
                events = game.step(*self.command)
                notices += game_notices(game, events, PLAYER)
                if events & (Event.HOLE | Event.RESET):
                    # The ball was put back at rest on a level board: level the knobs too, as a person would.
                    self.command = (0.0, 0.0)
                if game.done:
                    self.phase = Phase.FINISHED
        return notices

    # --- reading -----------------------------------------------------------------------
    def snapshot(self) -> Snapshot:
        with self.lock:
            st = self.game.sim.state
            g = self.game
            return Snapshot(
                self.phase, st.position, st.tilt, self.command, g.clock, g.play_time, g.hole_falls, g.resets, g.steps
            )

    def result(self) -> GameResult | None:
        with self.lock:
            return self.game.result() if self.phase is Phase.FINISHED else None

    def finished_game(self) -> Game | None:
        """The finished game, to save; it stays here until `discard()` (so a failed save loses nothing)."""
        with self.lock:
            return self.game if self.phase is Phase.FINISHED else None

    def discard(self) -> bool:
        with self.lock:
            if self.phase is not Phase.FINISHED:
                return False
            self._new_game()
            return True
