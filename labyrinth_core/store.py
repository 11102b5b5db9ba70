"""The demonstration store: game files under `<root>/<maze>/<id>.npz`, by id.

The shipped database is `demos/` at the top of the repository; the app and the CLI take
another root with `--demos-dir`.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from .errors import GameFileError
from .gamefile import GameFile, GameMeta, load_game, safe_id, save_game
from .game import Game
from .maze import Maze

ID_PATTERN = re.compile(r"^[A-Za-z0-9_-]{1,80}$")


def default_demos_dir() -> Path:
    """`demos/` beside the package (the repository's shipped database)."""
    return Path(__file__).resolve().parent.parent / "demos"


@dataclass(frozen=True)
class DemoEntry:
    id: str
    path: Path
    meta: GameMeta


class DemoStore:
    def __init__(self, root: str | Path | None = None) -> None:
        self.root = Path(root) if root is not None else default_demos_dir()

    def folder(self, maze_name: str) -> Path:
        return self.root / maze_name

    def _check_id(self, game_id: str) -> None:
        if not ID_PATTERN.match(game_id):
            raise GameFileError(f"bad demonstration id {game_id!r}: use letters, digits, '-' and '_' only")

    def list(self, maze: str | None = None, player: str | None = None, skip_bad: bool = True) -> list[DemoEntry]:
        """Entries sorted by id; `player` matches exactly or as a prefix ('human:' for all people)."""
        folders = [self.folder(maze)] if maze else sorted(p for p in self.root.glob("*") if p.is_dir())
        out = []
        for folder in folders:
            for path in sorted(folder.glob("*.npz")):
                try:
                    meta = load_game(path).meta
                except GameFileError:
                    if skip_bad:
                        continue
                    raise
                if player and not (meta.player == player or meta.player.startswith(player)):
                    continue
                out.append(DemoEntry(path.stem, path, meta))
        return out

    def path_of(self, game_id: str, maze: str | None = None) -> Path:
        self._check_id(game_id)
        folders = [self.folder(maze)] if maze else sorted(p for p in self.root.glob("*") if p.is_dir())
        for folder in folders:
            path = folder / f"{game_id}.npz"
            if path.exists():
                return path
        where = f"maze {maze!r}" if maze else "any maze"
        raise GameFileError(f"no demonstration {game_id!r} for {where} in {self.root}")

    def load(self, game_id: str, maze: Maze | None = None) -> GameFile:
        return load_game(self.path_of(game_id, maze.name if maze else None), maze)

    def save(self, game: Game, meta: GameMeta, game_id: str | None = None, overwrite: bool = False) -> DemoEntry:
        """Save into `<root>/<maze>/`; a fresh id is made from the player and time if none is given."""
        if game_id is None:
            base = safe_id(f"{meta.player.replace(':', '-')}-{meta.created.replace(':', '').replace('+0000', '')}")
            game_id, k = base, 1
            while (self.folder(meta.maze) / f"{game_id}.npz").exists():
                k += 1
                game_id = f"{base}-{k}"
        self._check_id(game_id)
        path = self.folder(meta.maze) / f"{game_id}.npz"
        if path.exists() and not overwrite:
            raise GameFileError(f"demonstration {game_id!r} already exists in {path.parent}")
        save_game(path, game, meta)
        return DemoEntry(game_id, path, meta)

    def delete(self, game_id: str, maze: str | None = None) -> Path:
        path = self.path_of(game_id, maze)
        path.unlink()
        return path
