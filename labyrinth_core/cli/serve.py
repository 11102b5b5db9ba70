"""`labyrinth serve`: the web app (play by tilting the board, record and replay demonstrations)."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..sessions.store import default_sessions_db
from ..viz.replay import default_replays_dir
from .options import add_demos_dir, add_maze, default_demos_help, maze_help, sessions_db


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--host", default="127.0.0.1", help="address to listen on (default: %(default)s; 0.0.0.0 for all)")
    p.add_argument(
        "--port",
        type=int,
        default=8080,
        help="port to listen on, 0 for any free one; if it is busy the next free one is used (default: %(default)s)",
    )
    add_maze(p, maze_help(purpose=" to open"))
    add_demos_dir(p, default_demos_help("demonstration database to list and save into"))
    p.add_argument(
        "--mazes-dir",
        type=Path,
        default=None,
        help="a folder of maze JSON files to offer in the maze menu besides the built-in mazes",
    )
    p.add_argument(
        "--replays-dir",
        type=Path,
        default=None,
        help=f"where 'Export replay page' writes HTML replays (default: {default_replays_dir()})",
    )
    p.add_argument(
        "--allow-origin",
        action="append",
        default=[],
        metavar="URL",
        help="also let the page at this origin (e.g. https://lab.example.com) use the app; repeatable. "
        "Otherwise only the app's own page may connect: other origins and Host names get HTTP 403",
    )
    p.add_argument(
        "--sessions-db",
        type=sessions_db,
        default=None,
        metavar="FILE",
        help=f"the practice sessions' SQLite database (default: {default_sessions_db()}); "
        "one server per file, `labyrinth practice` may share it",
    )
    p.add_argument(
        "--ray-address",
        default=None,
        metavar="ADDRESS",
        help="run practice sessions as tasks on this Ray cluster (e.g. ray://head:10001 or auto) "
        "instead of local worker processes",
    )
    p.add_argument(
        "--max-sessions",
        type=int,
        default=None,
        metavar="N",
        help="practice sessions that run at once, the rest queue (default: cores - 1, at least 1)",
    )


def add_commands(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "serve",
        help="open the web app: play the maze in the browser, record and replay demonstrations",
        description="Run the web app (http://127.0.0.1:8080 by default). Each browser tab plays its own "
        "game: grab the board with the mouse and push it to tilt it, or use the sliders. Finished games "
        "can be saved as demonstrations, listed, replayed in 3D, exported as HTML pages or deleted; agents "
        "learn from them (Watch) and practise in sessions that run on the server (Practice). "
        "Stop with Ctrl-C (or SIGTERM).",
    )
    add_arguments(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from app.config import (
        config_from_args,  # lazy: the app (viser) loads only to serve; the library never imports it at the top
    )
    from app.server import serve  # lazy: the app (viser) loads only to serve; the library never imports it at the top

    return serve(config_from_args(args))
