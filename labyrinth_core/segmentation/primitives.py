"""The five primitives of the marble maze and one observed instance of a primitive.

This is the interface between segmentation (which finds instances in observed games) and the
learners (which store them in memory and learn how to perform them).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum

import numpy as np

STATE_DIM = 6  # marble x, y (m), velocity x, y (m/s), board tilt x, y (rad)


class PrimitiveType(str, Enum):
    ROLL_TO_CORNER = "roll_to_corner"  # rolls along a wall and stops when it hits another wall
    CORNER = "corner"  # moved into a corner, then the board is almost levelled
    ROLL_OFF_WALL = "roll_off_wall"  # rolls along a wall and then off its end
    ROLL_FROM_WALL = "roll_from_wall"  # hits, or is on, a wall and is then manoeuvred off it
    GUIDE = "guide"  # rolled from one place to another without touching a wall

    @property
    def title(self) -> str:
        return self.value.replace("_", " ").title()


# The symbols of the paper's Figure 3.
SYMBOLS = {
    PrimitiveType.ROLL_TO_CORNER: "o",
    PrimitiveType.ROLL_OFF_WALL: "s",
    PrimitiveType.GUIDE: "D",
    PrimitiveType.ROLL_FROM_WALL: "*",
    PrimitiveType.CORNER: "x",
}


def game_states(position: np.ndarray, velocity: np.ndarray, tilt: np.ndarray) -> np.ndarray:
    """(N, 6) task states from a game's arrays."""
    return np.concatenate([position, velocity, tilt], axis=1)


@dataclass(frozen=True)
class PrimitiveInstance:
    """One use of a primitive found in an observed game.

    Steps are rows of the game's arrays: the instance covers [start, end). `state` is the
    6-D task state when it starts, `subgoal` the state at the start of the next primitive
    (the state at `end`, or the game's last state).
    """

    kind: PrimitiveType
    start: int
    end: int
    state: np.ndarray  # (6,)
    subgoal: np.ndarray  # (6,)
    states: np.ndarray  # (end - start, 6) task states during the instance
    commands: np.ndarray  # (end - start, 2) commanded tilts during the instance
    walls: tuple[int, ...] = ()  # walls involved (index into maze.walls + frame walls)
    normals: tuple[tuple[float, float], ...] = ()  # unit normals from each wall towards the ball
    game_id: str = ""
    extra: dict = field(default_factory=dict)

    @property
    def duration_steps(self) -> int:
        return self.end - self.start
