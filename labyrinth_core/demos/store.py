"""The demonstration store: game files under `<root>/<maze>/<id>.npz`, by id.

The shipped database is `demos/` at the top of the repository; the app and the CLI take
another root with `--demos-dir`. A file is only listed when it loads cleanly, sits in the
folder of the maze it was played on and, for a built-in maze, matches its current geometry;
`validate()` reports every other file and why.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from ..errors import GameFileError, MazeError
from ..sim.game import Game
from .gamefile import GameFile, GameMeta, load_game, safe_id, save_game
from ..sim.maze import Maze, builtin_maze_names, load_maze

ID_PATTERN = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_-]{0,79}$")
MAZE_FOLDER_PATTERN = re.compile(r"^[A-Za-z0-9][A-Za-z0-9 _.-]{0,99}$")
PLAYER_KINDS = ("human", "teacher", "agent", "policy")


def default_demos_dir() -> Path:
    """`demos/` beside the package (the repository's shipped database)."""
    return Path(__file__).resolve().parents[2] / "demos"


@lru_cache(maxsize=16)
def _builtin(name: str) -> Maze | None:
    return load_maze(name) if name in builtin_maze_names() else None


def player_matches(player: str, wanted: str | None) -> bool:
    """`wanted` is a whole player id ('teacher:3'), a kind ('human', 'teacher', ...) or a prefix ending in ':'."""
    if not wanted:
        return True
    if wanted in PLAYER_KINDS:
        return player.startswith(wanted + ":")
    if wanted.endswith(":"):
        return player.startswith(wanted)
    return player == wanted


@dataclass(frozen=True)
class DemoEntry:
    id: str
    path: Path
    meta: GameMeta

    @property
    def maze(self) -> str:
        return self.meta.maze


@dataclass(frozen=True)
class BadFile:
    """A file in the store that cannot be used, and why (one line)."""

    path: Path
    reason: str


class DemoStore:
    def __init__(self, root: str | Path | None = None) -> None:
        self.root = Path(root) if root is not None else default_demos_dir()

    # -- names -------------------------------------------------------------------------
    def folder(self, maze_name: str) -> Path:
        if not MAZE_FOLDER_PATTERN.match(maze_name):
            raise GameFileError(
                f"maze name {maze_name!r} cannot be a store folder: use letters, digits, ' ', '.', '-' and '_'"
            )
        return self.root / maze_name

    @staticmethod
    def check_id(game_id: str) -> None:
        if not ID_PATTERN.match(game_id):
            raise GameFileError(
                f"bad demonstration id {game_id!r}: use up to 80 letters, digits, '-' and '_', starting with a letter or digit"
            )

    def mazes(self) -> list[str]:
        """Names of the maze folders in the store."""
        if not self.root.is_dir():
            return []
        return sorted(p.name for p in self.root.iterdir() if p.is_dir() and MAZE_FOLDER_PATTERN.match(p.name))

    def _folders(self, maze: str | None) -> list[Path]:
        return [self.folder(maze)] if maze else [self.root / m for m in self.mazes()]

    # -- reading -----------------------------------------------------------------------
    def _load_checked(self, path: Path, maze: Maze | None = None) -> GameFile:
        """Load a store file and check that it is filed under, and fits, its maze."""
        folder = path.parent.name
        expected = maze if maze is not None else _builtin(folder)
        game = load_game(path, expected)
        if game.meta.maze != folder and (maze is None or game.meta.maze != maze.name):
            raise GameFileError(f"{path}: played on maze {game.meta.maze!r} but filed under {folder}/")
        return game

    def scan(self, maze: str | None = None) -> tuple[list[DemoEntry], list[BadFile]]:
        """Every game file in the store (or one maze's folder): the good ones and the bad ones."""
        good: list[DemoEntry] = []
        bad: list[BadFile] = []
        if maze is None and self.root.is_dir():
            for path in sorted(self.root.glob("*.npz")):
                bad.append(BadFile(path, f"{path}: not filed under a maze folder (<root>/<maze>/<id>.npz)"))
        for folder in self._folders(maze):
            if not folder.is_dir():
                continue
            for path in sorted(folder.glob("*.npz")):
                if not ID_PATTERN.match(path.stem):
                    bad.append(BadFile(path, f"{path}: the file name is not a valid demonstration id"))
                    continue
                try:
                    meta = self._load_checked(path).meta
                except GameFileError as exc:
                    bad.append(BadFile(path, str(exc)))
                    continue
                good.append(DemoEntry(path.stem, path, meta))
        return good, bad

    def list(self, maze: str | None = None, player: str | None = None, skip_bad: bool = True) -> list[DemoEntry]:
        """Usable entries sorted by maze, then id. `player`: see `player_matches`.

        Bad files are skipped (see `validate`), or with `skip_bad=False` the first one raises.
        """
        good, bad = self.scan(maze)
        if bad and not skip_bad:
            raise GameFileError(bad[0].reason)
        return [e for e in good if player_matches(e.meta.player, player)]

    def validate(self, maze: str | None = None) -> list[BadFile]:
        """The files that `list` skips, each with the reason."""
        return self.scan(maze)[1]

    def path_of(self, game_id: str, maze: str | None = None) -> Path:
        self.check_id(game_id)
        found = [f / f"{game_id}.npz" for f in self._folders(maze) if (f / f"{game_id}.npz").is_file()]
        if len(found) > 1:
            names = ", ".join(p.parent.name for p in found)
            raise GameFileError(f"demonstration {game_id!r} exists for several mazes ({names}): say which maze")
        if not found:
            where = f"maze {maze!r}" if maze else "any maze"
            raise GameFileError(f"no demonstration {game_id!r} for {where} in {self.root}")
        return found[0]

    def load(self, game_id: str, maze: Maze | str | None = None) -> GameFile:
        """Load by id; with a `Maze`, also check the game was played on that geometry."""
        maze_obj = maze if isinstance(maze, Maze) else None
        name = maze.name if isinstance(maze, Maze) else maze
        return self._load_checked(self.path_of(game_id, name), maze_obj)

    # -- writing -----------------------------------------------------------------------
    def new_id(self, meta: GameMeta) -> str:
        """A fresh id from the player and the time played: `teacher-7-2025-01-31T120000`."""
        stamp = meta.created.replace(":", "").replace("+0000", "Z")
        base = safe_id(f"{meta.player.replace(':', '-')}-{stamp}")[:70]
        game_id, k = base, 1
        while (self.folder(meta.maze) / f"{game_id}.npz").exists():
            k += 1
            game_id = f"{base}-{k}"
        return game_id

    def save(self, game: Game | dict, meta: GameMeta, game_id: str | None = None, overwrite: bool = False) -> DemoEntry:
        """Save into `<root>/<maze>/<id>.npz`; a fresh id is made from the player and time if none is given."""
        builtin = _builtin_or_none(meta.maze)
        if builtin is not None and builtin.geometry_hash() != meta.maze_hash:
            raise GameFileError(
                f"game played on a board named {meta.maze!r} whose geometry ({meta.maze_hash}) is not the built-in "
                f"{meta.maze!r} ({builtin.geometry_hash()}): rename that maze before storing its games"
            )
        game_id = self.new_id(meta) if game_id is None else game_id
        self.check_id(game_id)
        path = self.folder(meta.maze) / f"{game_id}.npz"
        if path.exists() and not overwrite:
            raise GameFileError(f"demonstration {game_id!r} already exists in {path.parent}")
        save_game(path, game, meta, overwrite=overwrite)
        return DemoEntry(game_id, path, meta)

    def delete(self, game_id: str, maze: str | None = None) -> Path:
        path = self.path_of(game_id, maze)
        try:
            path.unlink()
        except OSError as exc:
            raise GameFileError(f"cannot delete {path}: {exc.strerror or exc}") from None
        return path


def _builtin_or_none(name: str) -> Maze | None:
    try:
        return _builtin(name)
    except MazeError:
        return None
