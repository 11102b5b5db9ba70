"""What the sessions database holds, as the store hands it out: sessions, games, checkpoints, unreadable rows."""

from __future__ import annotations

from typing import Literal, NamedTuple

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from .config import SessionConfig, SessionState

Request = Literal["pause", "stop"]


class SessionRow(BaseModel):
    """One session as stored: what it was asked (config), which demonstrations, and where it stands."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    id: int
    created: str = Field(description="ISO 8601, UTC")
    config: SessionConfig
    state: SessionState
    reason: str | None = Field(None, description="why it failed or stopped")
    demo_ids: list[str]
    teacher_mean: float | None = Field(None, description="the teacher's mean game time on the maze (s)")
    games_done: int = Field(0, ge=0, description="game rows recorded")
    request: Request | None = Field(None, description="what the runner is asked to do after its current game")
    owner: str | None = Field(None, description='"host:pid" of the process running it')
    heartbeat: float | None = Field(None, description="time.time() of the owner's last game")


class GameRow(BaseModel):
    """One practice game's result."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    game: int = Field(ge=0, description="0-based")
    time: float = Field(description="s, with penalties")
    completed: bool
    hole_falls: int = Field(ge=0)
    resets: int = Field(ge=0)
    primitives: int | None = Field(None, ge=0, description="primitives used (None for the direct learners)")
    wall_s: float = Field(ge=0, description="wall-clock seconds the game took to play")


class Checkpoint(NamedTuple):
    games: int  # games finished when it was taken: the next game to play
    arrays: dict[str, np.ndarray]
    meta: dict


class UnreadableSession(NamedTuple):
    id: int
    reason: str

    def __str__(self) -> str:
        return f"session {self.id} is unreadable: {self.reason}"


class SessionListing(NamedTuple):
    """`scan`'s answer: the sessions that load, and the ones that do not with why."""

    rows: list[SessionRow]
    unreadable: list[UnreadableSession]
