"""Small real practice sessions for the app's tests: played to the end through the runner, in a
database of the test's own (a few seconds in all)."""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

from labyrinth_core.sessions.config import SessionConfig
from labyrinth_core.sessions.runner import new_session, run_session
from labyrinth_core.sessions.store import SessionStore

MAZE = "brio-easy"  # the shipped demonstrations include this maze's teacher games


class Sessions(NamedTuple):
    db: Path
    primitive: int  # primitives (tables), 2 games played, checkpointed after each
    direct: int  # the direct Q-learner, 2 short games played
    waiting: int | None  # queued, no game yet (None when not asked for)
    elsewhere: int | None  # queued on another maze


def played_sessions(db: Path, queued: bool = True) -> Sessions:
    """Two finished sessions on MAZE and (`queued`) two that never ran: one on MAZE, one on brio-medium."""
    with SessionStore(db) as store:
        primitive = new_session(
            store,
            SessionConfig(
                maze=MAZE, learner="primitives", demos=2, games=2, checkpoint_every=1, max_game_seconds=120.0
            ),
        )
        run_session(store, primitive)
        direct = new_session(
            store,
            SessionConfig(maze=MAZE, learner="direct", demos=2, games=2, checkpoint_every=1, max_game_seconds=20.0),
        )
        run_session(store, direct)
        waiting = elsewhere = None
        if queued:
            waiting = new_session(store, SessionConfig(maze=MAZE, demos=2, games=5))
            elsewhere = new_session(store, SessionConfig(maze="brio-medium", demos=2, games=5))
    return Sessions(db, primitive, direct, waiting, elsewhere)
