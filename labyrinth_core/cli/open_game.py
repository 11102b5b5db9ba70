"""The GAME argument of `demos show|replay` and `segment`: a store id or a game file's path,
and the maze the game is shown on (--maze, or the built-in maze the game names)."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from ..demos.gamefile import GameFile, GameMeta, load_game
from ..demos.store import AmbiguousIdError, DemoStore
from ..errors import GameFileError, LabyrinthError
from ..sim.maze import Maze, builtin_maze_names, load_maze


def is_game_path(text: str) -> bool:
    """A path rather than a store id: what an id cannot be (it has no '/' and no suffix)."""
    return text.endswith(".npz") or "/" in text or Path(text).is_file()


def maze_of(meta: GameMeta, option: str | None) -> Maze:
    """The maze a game is shown on: --maze if given, else the built-in maze the game names;
    either must have the geometry the game was played on."""
    if option:
        maze = load_maze(option)
    elif meta.maze in builtin_maze_names():
        maze = load_maze(meta.maze)
    else:
        raise LabyrinthError(f"the game was played on maze {meta.maze!r}, which is not built in: pass --maze FILE")
    if maze.geometry_hash() != meta.maze_hash:
        raise GameFileError(
            f"the game was played on maze {meta.maze!r} (geometry {meta.maze_hash}), "
            f"not on {maze.name!r} as it is now (geometry {maze.geometry_hash()})"
        )
    return maze


@contextmanager
def asking_for_maze() -> Iterator[None]:
    """Looking up a store id: an id stored for several mazes is told apart with --maze."""
    try:
        yield
    except AmbiguousIdError as exc:
        raise LabyrinthError(f"{exc.problem}: say which with --maze") from None


def open_game(text: str, maze_option: str | None, store: DemoStore) -> tuple[GameFile, Maze]:
    """A game by store id (looked up under --maze's name when given) or by path, and its maze."""
    if is_game_path(text):
        game = load_game(text)
    else:
        with asking_for_maze():
            game = store.load(text, load_maze(maze_option).name if maze_option else None)
    return game, maze_of(game.meta, maze_option)
