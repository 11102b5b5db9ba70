"""The `session` policy (see labyrinth_core.policies): a practice session's player at its newest checkpoint.

    session:N            session N of the default sessions database (runs/sessions.sqlite)
    session:N,db=FILE    session N of the database FILE

Learning is frozen: the player plays as the session left it, so games with the same seeds give the
same times. The database is only read (a missing one is an error, never created). The policy's
`trained_on` names the maze the session practised on, which the caller checks against the maze
it plays.
"""

from __future__ import annotations

from contextlib import closing
from pathlib import Path

from ..errors import LabyrinthError, PolicyError
from ..sim.game import Policy
from .runner import practised_agent
from .store import SessionStore, default_sessions_db

KEYS = ("db",)


def parse_session_spec(args: str) -> tuple[int, Path]:
    """(session id, database path) of `N[,db=FILE]`; PolicyError in one line otherwise."""
    first, *rest = [part.strip() for part in args.split(",")]
    if not (first.isascii() and first.isdigit()) or len(first) > 12:
        raise PolicyError(f"session policy: give the session's id, session:N[,db=FILE] (got {args!r})")
    db = default_sessions_db()
    for part in rest:
        key, eq, value = part.partition("=")
        if key not in KEYS or not eq or not value:
            raise PolicyError(f"session policy takes db=FILE after the id (got {part!r})")
        db = Path(value)
    return int(first), db


def make_session_policy(args: str) -> Policy:
    sid, db = parse_session_spec(args)
    if not db.exists():
        raise PolicyError(f"session policy: no sessions database at {db}")
    try:
        with closing(SessionStore(db)) as store:
            row = store.get(sid)
            player = practised_agent(store, sid)
    except LabyrinthError as exc:
        raise PolicyError(f"session policy: {exc}") from None
    player.trained_on = row.config.maze  # type: ignore[union-attr]  # a plain attribute the caller reads
    return player
