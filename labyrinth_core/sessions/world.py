"""What every learner of a session shares, whichever kind it is (sessions/learners.py: the
primitive learners; sessions/direct.py: the direct ones): the world it plays on, the envelope of
its checkpoints' meta, and the shape of a game's path as the board replays it. Its own module so
that the two kinds of learner and their factory import it, and not each other both ways.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..demos.store import DemoStore
from ..sim.game import GameRules
from ..sim.maze import Maze, load_maze
from ..sim.physics import PhysicsConfig
from ..sim.progress import PathProgress
from .config import SessionConfig, SessionConfigError

STATE_FORMAT = 1  # of a checkpoint's meta


class SessionWorld(NamedTuple):
    """What every learner of a session plays on: the maze, its path progress, the game rules."""

    maze: Maze
    progress: PathProgress
    rules: GameRules
    physics: PhysicsConfig
    demos: DemoStore


def session_world(config: SessionConfig) -> SessionWorld:
    maze = load_maze(config.maze)
    return SessionWorld(
        maze,
        PathProgress(maze),
        GameRules(max_game_seconds=config.max_game_seconds),
        PhysicsConfig(),
        DemoStore(config.demos_dir),
    )


def check_meta(meta: dict, learner: str) -> None:
    if meta.get("format") != STATE_FORMAT or meta.get("learner") != learner:
        raise SessionConfigError(
            f"the checkpoint is of format {meta.get('format')!r} for learner "
            f"{meta.get('learner')!r}; this session's {learner} learner reads format "
            f"{STATE_FORMAT}"
        )


def trajectory(time_s: np.ndarray, position: np.ndarray, tilt: np.ndarray) -> dict[str, np.ndarray]:
    """A game's path as the board replays it: float32 arrays t, x, y, tilt_x, tilt_y (one per step)."""
    f = np.float32
    return {
        "t": np.asarray(time_s, dtype=f),
        "x": np.asarray(position[:, 0], dtype=f),
        "y": np.asarray(position[:, 1], dtype=f),
        "tilt_x": np.asarray(tilt[:, 0], dtype=f),
        "tilt_y": np.asarray(tilt[:, 1], dtype=f),
    }
