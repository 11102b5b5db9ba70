"""The mazes a player can pick (the built-ins, every `*.json` in the mazes folder, and `--maze FILE`),
and their path-progress tables, shared by every tab."""

from __future__ import annotations

import threading
from pathlib import Path

from labyrinth_core.errors import MazeError
from labyrinth_core.sim.maze import Maze, builtin_maze_names, load_maze
from labyrinth_core.sim.progress import PathProgress

_progress_cache: dict[str, PathProgress] = {}
_progress_lock = threading.Lock()


def shared_progress(maze: Maze) -> PathProgress:
    """The maze's path-progress table, built once per geometry and shared by every tab (it is read-only)."""
    key = maze.geometry_hash()
    with _progress_lock:
        progress = _progress_cache.get(key)
        if progress is None:
            if len(_progress_cache) >= 16:
                _progress_cache.pop(next(iter(_progress_cache)))
            progress = _progress_cache[key] = PathProgress(maze)
        return progress


class MazeCatalog:
    def __init__(self, mazes_dir: str | Path | None = None, extra: list[str] | None = None) -> None:
        self.mazes_dir = Path(mazes_dir) if mazes_dir is not None else None
        if self.mazes_dir is not None and not self.mazes_dir.is_dir():
            raise MazeError(f"the mazes folder {self.mazes_dir} does not exist or is not a folder")
        self.extra = [e for e in (extra or []) if e not in builtin_maze_names()]

    def choices(self) -> list[str]:
        """Labels for the maze menu, read afresh (a file dropped into the folder shows up)."""
        labels = list(builtin_maze_names())
        labels += [str(Path(e)) for e in self.extra]
        if self.mazes_dir is not None:
            labels += [str(p) for p in sorted(self.mazes_dir.glob("*.json")) if str(p) not in labels]
        return labels

    def load(self, label: str) -> Maze:
        """The maze for a menu label; a file that fails validation raises MazeError with the reason."""
        if label not in self.choices():
            raise MazeError(f"no maze {label!r} in the menu (it may have been removed from the mazes folder)")
        return load_maze(label)
