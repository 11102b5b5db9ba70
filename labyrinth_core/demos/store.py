"""The demonstration store: game files under `<root>/<maze>/<id>.npz`, by id.

The shipped database is `demos/` at the top of the repository; the app and the CLI take
another root with `--demos-dir`. A file is only listed when it loads cleanly, sits in the
folder of the maze it was played on and, for a built-in maze, matches its current geometry;
`validate()` reports every other file and why. No reader raises for one bad file: `scan()`
and `load_games()` return what they could use together with what they skipped and why.
"""

from __future__ import annotations

import hashlib
import os
import re
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import NamedTuple

from ..errors import GameFileError, GameFileExistsError, MazeError, one_line
from ..files import read_regular_file
from ..sim.game import Game
from ..sim.maze import Maze, builtin_maze_names, load_maze
from .gamefile import MAX_FILE_BYTES, GameFile, GameMeta, load_game, safe_id, save_game

# Matched with fullmatch: `$` also matches before a trailing newline.
ID_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9_-]{0,79}")
MAZE_FOLDER_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9 _.-]{0,99}")
PLAYER_KINDS = ("human", "teacher", "agent", "policy")
# Saving under a fresh id retries with the next one when another process took it first.
MAX_ID_ATTEMPTS = 1000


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
    content_hash: str = ""  # SHA-256 (hex) of the file as read; see `inputs_fingerprint`

    @property
    def maze(self) -> str:
        return self.meta.maze


@dataclass(frozen=True)
class BadFile:
    """A file in the store that cannot be used, and why (one line)."""

    path: Path
    reason: str

    def to_json(self) -> dict[str, str]:
        """{path, reason}: how reports (summary.json, --json) list a skipped file."""
        return {"path": str(self.path), "reason": self.reason}

    @classmethod
    def from_json(cls, data: dict[str, str]) -> BadFile:
        return cls(Path(data["path"]), data["reason"])


class Listing(NamedTuple):
    """What a reader found: the usable entries, and the files it skipped (each with the reason).

    A tuple, so `entries, skipped = store.scan()` reads as well as `listing.entries`."""

    entries: list[DemoEntry]
    skipped: list[BadFile]


class LoadedGames(NamedTuple):
    """Games loaded for use, and the files skipped on the way (each with the reason)."""

    games: list[GameFile]
    skipped: list[BadFile]


class AmbiguousIdError(GameFileError):
    """An id stored for several mazes: the caller has to say which maze (callers name that their own way)."""

    def __init__(self, game_id: str, mazes: Sequence[str]) -> None:
        self.game_id, self.mazes = game_id, list(mazes)
        super().__init__(f"{self.problem}: say which maze")

    @property
    def problem(self) -> str:
        return f"demonstration {self.game_id!r} exists for several mazes ({', '.join(self.mazes)})"


def describe_skipped(skipped: Sequence[BadFile], most: int = 3) -> str:
    """One line for readers to print: 'skipped 2 unreadable game files: a.npz, b.npz' ('' if none)."""
    if not skipped:
        return ""
    names = ", ".join(str(b.path) for b in skipped[:most])
    more = f" and {len(skipped) - most} more" if len(skipped) > most else ""
    return f"skipped {len(skipped)} unreadable game file{'s' * (len(skipped) != 1)}: {names}{more}"


def inputs_fingerprint(entries: Iterable[DemoEntry]) -> str:
    """A hash of which games these are and what their files hold: equal only for the same inputs.

    For resuming work done on a database: a game added, removed or rewritten changes it."""
    h = hashlib.sha256()
    for e in sorted(entries, key=lambda e: (e.maze, e.id)):
        h.update(f"{e.maze}/{e.id}:{e.content_hash}\n".encode())
    return h.hexdigest()[:16]


def file_content_hash(path: str | Path) -> str:
    """SHA-256 (hex) of a game file's bytes, read with the same limits as `load_game`."""
    return hashlib.sha256(read_regular_file(path, MAX_FILE_BYTES, "game file", GameFileError)).hexdigest()


def _npz_files(folder: Path) -> list[Path]:
    """The `*.npz` names in `folder`, sorted (OSError if it cannot be listed)."""
    with os.scandir(folder) as it:
        return sorted(folder / e.name for e in it if e.name.endswith(".npz"))


class DemoStore:
    def __init__(self, root: str | Path | None = None) -> None:
        self.root = Path(root) if root is not None else default_demos_dir()

    # -- names -------------------------------------------------------------------------
    def folder(self, maze_name: str) -> Path:
        if not MAZE_FOLDER_PATTERN.fullmatch(maze_name):
            raise GameFileError(
                f"maze name {maze_name!r} cannot be a store folder: use letters, digits, ' ', '.', '-' and '_'"
            )
        return self.root / maze_name

    @staticmethod
    def check_id(game_id: str) -> None:
        if not ID_PATTERN.fullmatch(game_id):
            raise GameFileError(
                f"bad demonstration id {game_id!r}: use up to 80 letters, digits, '-' and '_', starting with a letter or digit"
            )

    def contains(self, path: str | Path) -> bool:
        """Whether `path` is the store's root or lies inside it (links resolved).

        Writers of pages, pictures and other outputs refuse such targets: replacing a game file
        with a replay page, or dropping a picture among the games, damages the database."""
        root = self.root.resolve()
        target = Path(path).resolve()
        return target == root or root in target.parents

    def mazes(self) -> list[str]:
        """Names of the maze folders in the store ([] if the root is missing or cannot be listed)."""
        try:
            return sorted(p.name for p in self.root.iterdir() if p.is_dir() and MAZE_FOLDER_PATTERN.fullmatch(p.name))
        except OSError:
            return []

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

    def _walk(self, maze: str | None, maze_obj: Maze | None = None) -> Iterator[GameFile | BadFile]:
        """Every game file in the store (or one maze's folder), loaded, or a BadFile saying why not."""
        if maze is None:
            try:
                loose = _npz_files(self.root) if self.root.is_dir() else []
            except OSError as exc:
                yield BadFile(self.root, f"{self.root}: cannot list the folder: {exc.strerror or one_line(exc)}")
                return
            for path in loose:
                yield BadFile(path, f"{path}: not filed under a maze folder (<root>/<maze>/<id>.npz)")
        for folder in self._folders(maze):
            try:
                paths = _npz_files(folder) if folder.is_dir() else []
            except OSError as exc:
                yield BadFile(folder, f"{folder}: cannot list the folder: {exc.strerror or one_line(exc)}")
                continue
            for path in paths:
                if not ID_PATTERN.fullmatch(path.stem):
                    yield BadFile(path, f"{path}: the file name is not a valid demonstration id")
                    continue
                try:
                    yield self._load_checked(path, maze_obj)
                except GameFileError as exc:
                    yield BadFile(path, str(exc))

    def scan(self, maze: Maze | str | None = None, player: str | None = None) -> Listing:
        """Every game file in the store (or one maze's folder): the usable entries (optionally
        one player's, see `player_matches`) and every file skipped, with the reason. With a `Maze`
        (a maze file, say), games not played on its geometry are skipped too, as in `load_games`."""
        maze_obj = maze if isinstance(maze, Maze) else None
        name = maze.name if isinstance(maze, Maze) else maze
        entries: list[DemoEntry] = []
        skipped: list[BadFile] = []
        for found in self._walk(name, maze_obj):
            if isinstance(found, BadFile):
                skipped.append(found)
            elif player_matches(found.meta.player, player):
                entries.append(DemoEntry(found.id, found.path, found.meta, found.content_hash))
        return Listing(entries, skipped)

    def load_games(self, maze: Maze | str | None = None, player: str | None = None) -> LoadedGames:
        """The games themselves (each file read once), and the files skipped. With a `Maze`,
        games not played on its geometry are skipped too."""
        maze_obj = maze if isinstance(maze, Maze) else None
        name = maze.name if isinstance(maze, Maze) else maze
        games: list[GameFile] = []
        skipped: list[BadFile] = []
        for found in self._walk(name, maze_obj):
            if isinstance(found, BadFile):
                skipped.append(found)
            elif player_matches(found.meta.player, player):
                games.append(found)
        return LoadedGames(games, skipped)

    def list(self, maze: str | None = None, player: str | None = None, skip_bad: bool = True) -> list[DemoEntry]:
        """Usable entries sorted by maze, then id. `player`: see `player_matches`.

        Bad files are skipped (see `scan` for which), or with `skip_bad=False` the first one raises.
        """
        entries, skipped = self.scan(maze, player)
        if skipped and not skip_bad:
            raise GameFileError(skipped[0].reason)
        return entries

    def validate(self, maze: str | None = None) -> list[BadFile]:
        """The files that `list` skips, each with the reason."""
        return self.scan(maze).skipped

    def path_of(self, game_id: str, maze: str | None = None) -> Path:
        self.check_id(game_id)
        found = [f / f"{game_id}.npz" for f in self._folders(maze) if (f / f"{game_id}.npz").is_file()]
        if len(found) > 1:
            raise AmbiguousIdError(game_id, [p.parent.name for p in found])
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
        """Save into `<root>/<maze>/<id>.npz`; a fresh id is made from the player and time if none is given
        (and the next one taken if another process saves under it first)."""
        builtin = _builtin_or_none(meta.maze)
        if builtin is not None and builtin.geometry_hash() != meta.maze_hash:
            raise GameFileError(
                f"game played on a board named {meta.maze!r} whose geometry ({meta.maze_hash}) is not the built-in "
                f"{meta.maze!r} ({builtin.geometry_hash()}): rename that maze before storing its games"
            )
        if game_id is not None:
            self.check_id(game_id)
            path = self.folder(meta.maze) / f"{game_id}.npz"
            if path.exists() and not overwrite:
                raise GameFileError(f"demonstration {game_id!r} already exists in {path.parent}")
            save_game(path, game, meta, overwrite=overwrite)
            return DemoEntry(game_id, path, meta, file_content_hash(path))
        for _ in range(MAX_ID_ATTEMPTS):
            game_id = self.new_id(meta)
            path = self.folder(meta.maze) / f"{game_id}.npz"
            try:
                save_game(path, game, meta, overwrite=False)  # creates the name exclusively
            except GameFileExistsError:
                continue  # taken since new_id looked: the next call finds it and moves on
            return DemoEntry(game_id, path, meta, file_content_hash(path))
        raise GameFileError(f"no free demonstration id for {meta.player} in {self.folder(meta.maze)}")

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
