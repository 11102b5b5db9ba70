"""The app's demonstration library: one DemoStore shared by every tab, with change notices.

Saving, deleting and listing go through here so that every open tab's list follows at
once: a save or delete in one tab, or a file added or removed behind the app's back
(found by `poll()`), calls every subscriber with the maze's name. Listing goes through the
store's `scan`: a file that cannot be used (malformed, too large, a FIFO, a link to a device)
is skipped and reported, never read without bounds, and never stops the others from listing.
"""

from __future__ import annotations

import logging
import os
import threading
from collections.abc import Callable
from pathlib import Path

from labyrinth_core.demos.gamefile import GameFile, GameMeta
from labyrinth_core.demos.store import DemoEntry, DemoStore, Listing
from labyrinth_core.errors import GameFileError
from labyrinth_core.sim.game import Game
from labyrinth_core.sim.maze import Maze

log = logging.getLogger(__name__)
Listener = Callable[[str], None]


class DemoLibrary:
    def __init__(self, store: DemoStore) -> None:
        self.store = store
        self._lock = threading.RLock()
        self._listeners: dict[int, Listener] = {}
        self._next_key = 0
        self._cache: dict[str, tuple[tuple, Listing]] = {}  # maze name -> (folder signature, its scan)

    # --- subscribers ---------------------------------------------------------------
    def subscribe(self, listener: Listener) -> Callable[[], None]:
        """Call `listener(maze_name)` whenever that maze's demonstrations change; returns an unsubscribe."""
        with self._lock:
            key = self._next_key
            self._next_key += 1
            self._listeners[key] = listener

        def unsubscribe() -> None:
            with self._lock:
                self._listeners.pop(key, None)

        return unsubscribe

    def _notify(self, maze_name: str) -> None:
        with self._lock:
            listeners = list(self._listeners.values())
        for fn in listeners:
            try:
                fn(maze_name)
            except Exception:  # a tab that is going away must not stop the others from hearing
                log.exception("demonstration listener failed")

    # --- listing -------------------------------------------------------------------
    def _signature(self, maze_name: str) -> tuple:
        folder = self.store.folder(maze_name)
        try:
            with os.scandir(folder) as it:
                return tuple(
                    sorted((e.name, e.stat().st_mtime_ns, e.stat().st_size) for e in it if e.name.endswith(".npz"))
                )
        except (FileNotFoundError, NotADirectoryError):  # no folder yet, or a file gone between scandir and stat
            return ()

    def _scan(self, maze_name: str) -> Listing:
        """The folder's scan, read again only when a file in it was added, removed or changed."""
        sig = self._signature(maze_name)
        cached = self._cache.get(maze_name)
        if cached is None or cached[0] != sig:
            cached = (sig, self.store.scan(maze=maze_name))
            self._cache[maze_name] = cached
        return cached[1]

    def listing(self, maze: Maze) -> Listing:
        """This maze's readable demonstrations (same name and geometry), newest first, and the
        files of its folder that were skipped, each with the reason."""
        with self._lock:
            entries, skipped = self._scan(maze.name)
        h = maze.geometry_hash()
        mine = sorted((e for e in entries if e.meta.maze_hash == h), key=lambda e: (e.meta.created, e.id), reverse=True)
        return Listing(mine, list(skipped))

    def entries(self, maze: Maze) -> list[DemoEntry]:
        """This maze's readable demonstrations (same name and geometry), newest first."""
        return self.listing(maze).entries

    def poll(self) -> list[str]:
        """Look for changes made behind the app's back in every maze listed so far; notify; return the mazes."""
        changed = []
        with self._lock:
            for name, (sig, _) in list(self._cache.items()):
                if self._signature(name) != sig:
                    self._cache.pop(name)
                    changed.append(name)
        for name in changed:
            self._notify(name)
        return changed

    # --- changes -------------------------------------------------------------------
    def save(self, game: Game, player: str) -> DemoEntry:
        """Save a finished game under a fresh id (atomic write), then tell every tab."""
        meta = GameMeta.for_game(game, player=player)
        with self._lock:  # fresh-id choice and write as one, so two tabs never pick the same id
            entry = self.store.save(game, meta)
            self._cache.pop(meta.maze, None)
        self._notify(meta.maze)
        return entry

    def delete(self, game_id: str, maze_name: str) -> Path:
        with self._lock:
            try:
                path = self.store.delete(game_id, maze_name)
            finally:
                self._cache.pop(maze_name, None)
        self._notify(maze_name)
        return path

    def load(self, game_id: str, maze: Maze) -> GameFile:
        """Load one demonstration; if its file has gone, the lists are refreshed before the error is raised."""
        try:
            return self.store.load(game_id, maze)
        except GameFileError:
            with self._lock:
                self._cache.pop(maze.name, None)
            self._notify(maze.name)
            raise
