"""The web app's options (`AppConfig`), and building them from `labyrinth serve`'s parsed flags.

The CLI declares the flags (`labyrinth_core.cli.serve`); the app only reads the namespace they
fill, so the app never imports the CLI.
"""

from __future__ import annotations

import argparse
import socket
from dataclasses import dataclass
from pathlib import Path

from app.origin import normalise_origin
from labyrinth_core.errors import LabyrinthError
from labyrinth_core.sim.maze import DEFAULT_MAZE

POLL_SECONDS = 1.0  # how often the demonstration folders are checked for changes made elsewhere


@dataclass(frozen=True)
class AppConfig:
    host: str = "127.0.0.1"
    port: int = 8080
    maze: str = DEFAULT_MAZE
    demos_dir: Path | None = None
    mazes_dir: Path | None = None
    replays_dir: Path | None = None
    poll_seconds: float = POLL_SECONDS
    allow_origins: tuple[str, ...] = ()  # pages besides the app's own that may use it (see app.origin)
    sessions_db: Path | None = None  # the practice sessions' database (None: runs/sessions.sqlite)
    ray_address: str | None = None  # run practice sessions on this Ray cluster instead of local processes
    max_sessions: int | None = None  # sessions practising at once (None: cores - 1, at least 1)


def check_host(host: str) -> None:
    """Fail in one line when `host` is not an address of this machine.

    viser answers any bind error by trying the next port, so without this check a mistyped or
    foreign --host makes `serve` hang silently instead of saying what is wrong.
    """
    try:
        family, kind, proto, _, address = socket.getaddrinfo(
            host or None, 0, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE
        )[0]
        with socket.socket(family, kind, proto) as probe:
            probe.bind(address)
    except OSError as exc:
        raise LabyrinthError(f"cannot listen on --host {host}: {exc.strerror or exc}") from None


def config_from_args(args: argparse.Namespace) -> AppConfig:
    """The options of `labyrinth serve`, checked; LabyrinthError says what is wrong."""
    if not 0 <= args.port <= 65535:
        raise LabyrinthError(f"--port must be between 0 and 65535, got {args.port}")
    check_host(args.host)
    for flag, folder in (("--replays-dir", args.replays_dir), ("--demos-dir", args.demos_dir)):
        if folder is not None and folder.exists() and not folder.is_dir():
            raise LabyrinthError(f"{flag} {folder} is a file, not a folder")
    sessions_db = getattr(args, "sessions_db", None)
    if sessions_db is not None and sessions_db.is_dir():
        raise LabyrinthError(f"--sessions-db {sessions_db} is a folder, not a database file")
    max_sessions = getattr(args, "max_sessions", None)
    if max_sessions is not None and max_sessions < 1:
        raise LabyrinthError(f"--max-sessions must be at least 1, got {max_sessions}")
    # A namespace built without the --allow-origin flag allows no other page.
    origins = tuple(normalise_origin(url) for url in getattr(args, "allow_origin", None) or ())
    return AppConfig(
        args.host,
        args.port,
        args.maze,
        args.demos_dir,
        args.mazes_dir,
        args.replays_dir,
        allow_origins=origins,
        sessions_db=sessions_db,
        ray_address=getattr(args, "ray_address", None),
        max_sessions=max_sessions,
    )
