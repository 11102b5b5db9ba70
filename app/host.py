"""What a feature sees of its tab: the `TabHost` protocol `app.tab.Tab` satisfies, the `BoardHolder`
protocol of every feature that can take the board, and the `GuiClock` that paces panel redraws.

The features type their tab against these (not `Tab`), so that the tab imports its features and
no feature imports the tab back.
"""

from __future__ import annotations

from pathlib import Path
from typing import Protocol

import viser

from app.board.view import BoardView
from app.mazes import MazeCatalog
from app.recording import DemoLibrary
from app.sessions import SessionHub
from labyrinth_core.sim.maze import Maze

GUI_HZ = 10  # text and sliders: people cannot read faster, and each update is a message


class GuiClock:
    """When the panels are next redrawn: at GUI_HZ, or at once when something must be seen now."""

    def __init__(self) -> None:
        self._due = 0.0

    def due(self, now: float, force: bool = False) -> bool:
        if now >= self._due or force:
            self._due = now + 1.0 / GUI_HZ
            return True
        return False


class BoardHolder(Protocol):
    """A feature whose game the board can show; it lets go of the board when another takes it."""

    def release(self) -> None: ...


class TabHost(Protocol):
    """The tab as its features use it: its viser client and board, the server's shared catalogues,
    and the hand-over of the board between features."""

    client: viser.ClientHandle
    view: BoardView
    sessions: SessionHub
    catalog: MazeCatalog
    library: DemoLibrary
    replays_dir: Path
    maze_label: str

    @property
    def maze(self) -> Maze: ...

    @property
    def closed(self) -> bool: ...

    def board_holder(self) -> BoardHolder: ...

    def take_board(self, feature: BoardHolder) -> None: ...

    def load_maze(self, label: str, maze: Maze) -> None: ...

    def refresh_demos(self) -> None: ...
