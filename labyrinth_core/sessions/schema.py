"""The sessions database's tables and schema version, and the checks that a file is one this labyrinth can use."""

from __future__ import annotations

import sqlite3
from pathlib import Path

from .errors import SessionDatabaseError

SCHEMA_VERSION = 1  # PRAGMA user_version of a sessions database; 0 is a new (empty) file

SCHEMA = """
CREATE TABLE sessions (
    id           INTEGER PRIMARY KEY AUTOINCREMENT,  -- never reused
    created      TEXT NOT NULL,                      -- ISO 8601, UTC
    config       TEXT NOT NULL,                      -- SessionConfig JSON
    state        TEXT NOT NULL CHECK (state IN ('queued', 'running', 'paused', 'done', 'failed')),
    reason       TEXT,
    demo_ids     TEXT NOT NULL,                      -- JSON list of the demonstrations used
    teacher_mean REAL,
    games_done   INTEGER NOT NULL DEFAULT 0,
    request      TEXT CHECK (request IN ('pause', 'stop')),
    owner        TEXT,                               -- "host:pid" while running
    heartbeat    REAL                                -- time.time() of the owner's last sign of life
);
CREATE TABLE games (
    session    INTEGER NOT NULL REFERENCES sessions(id) ON DELETE CASCADE,
    game       INTEGER NOT NULL CHECK (game >= 0),
    time       REAL NOT NULL,
    completed  INTEGER NOT NULL,
    hole_falls INTEGER NOT NULL,
    resets     INTEGER NOT NULL,
    primitives INTEGER,
    wall_s     REAL NOT NULL,
    PRIMARY KEY (session, game)
) WITHOUT ROWID;
CREATE TABLE checkpoints (                           -- the newest only
    session INTEGER PRIMARY KEY REFERENCES sessions(id) ON DELETE CASCADE,
    games   INTEGER NOT NULL,
    arrays  BLOB NOT NULL,                           -- npz
    meta    TEXT NOT NULL                            -- JSON object
);
CREATE TABLE last_games (                            -- the newest finished game's trajectory
    session INTEGER PRIMARY KEY REFERENCES sessions(id) ON DELETE CASCADE,
    game    INTEGER NOT NULL,
    arrays  BLOB NOT NULL                            -- npz
);
"""
TABLES = {"sessions", "games", "checkpoints", "last_games"}


def read_schema(db: sqlite3.Connection) -> tuple[int, set[str]]:
    """The file's schema version and table names (the first read of a file: a non-SQLite file fails here)."""
    version = int(db.execute("PRAGMA user_version").fetchone()[0])
    return version, {r[0] for r in db.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}


def check_schema(path: Path, version: int, tables: set[str]) -> None:
    """Refuse a file that is not (or not yet) a sessions database this labyrinth can use."""
    if version > SCHEMA_VERSION:
        raise SessionDatabaseError(
            f"{path} was made by a newer labyrinth (schema {version} > {SCHEMA_VERSION}): "
            "upgrade labyrinth, or give --sessions-db another file"
        )
    if version == 0 and tables:
        raise SessionDatabaseError(
            f"{path} is an SQLite database of something else (tables: {', '.join(sorted(tables)[:5])}), "
            "not a labyrinth sessions database"
        )
    missing = TABLES - tables
    if version == SCHEMA_VERSION and missing:
        raise SessionDatabaseError(
            f"{path} is not a labyrinth sessions database: schema {version} without the table(s) "
            f"{', '.join(sorted(missing))}"
        )


def create_schema(db: sqlite3.Connection) -> None:
    """The tables and the version, inside the caller's write transaction (all or nothing)."""
    for statement in SCHEMA.split(";"):
        if statement.strip():
            db.execute(statement)
    db.execute(f"PRAGMA user_version = {SCHEMA_VERSION}")
