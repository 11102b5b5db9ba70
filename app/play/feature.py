"""Play: the tab's own game on the board, from the Play panel and from grabbing the board.

The game (`PlaySession`) is stepped by the tab's loop whenever no other feature has the board;
a push on the board or a slider starts (or resumes) it, and a finished game is saved as a
demonstration or discarded.
"""

from __future__ import annotations

import logging
import time

from app.host import GuiClock, TabHost
from app.notices import PLAYER_TITLES, tell
from app.play.panel import PlayPanel
from app.play.session import Phase, PlaySession, player_id
from labyrinth_core.errors import LabyrinthError, one_line
from labyrinth_core.sim.notices import describe_result

log = logging.getLogger(__name__)


class PlayFeature:
    def __init__(self, tab: TabHost, session: PlaySession, maze_choices: list[str], maze_label: str) -> None:
        self.tab = tab
        self.session = session
        self._finished_shown = False
        self._drag_epoch: tuple[int, int] = (0, 0)  # (game, penalties) when the board was grabbed
        self.panel = PlayPanel(tab.client.gui, self, maze_choices, maze_label, session.max_tilt)

    @property
    def has_board(self) -> bool:
        return self.tab.board_holder() is self

    def release(self) -> None:
        """Another feature takes the board: the game waits."""
        self.session.pause()

    def frame(self, now: float, gui: GuiClock) -> None:
        for notice in self.session.catch_up(now):
            tell(self.tab.client, self.tab.view, notice, PLAYER_TITLES)
        snap = self.session.snapshot()
        self.tab.view.show(snap.tilt, snap.position)
        finished = snap.phase is Phase.FINISHED
        if gui.due(now, force=finished and not self._finished_shown):
            self.panel.show_snapshot(snap)
            self._show_finished(finished)

    def _show_finished(self, finished: bool) -> None:
        if finished and not self._finished_shown:
            res = self.session.result()
            if res is not None:
                self.panel.show_finished(f"You {describe_result(res)}.")
                self._finished_shown = True
        elif not finished and self._finished_shown:
            self.panel.show_finished(None)
            self._finished_shown = False

    # --- from the board ------------------------------------------------------------------
    def _penalties(self) -> int:
        g = self.session.game
        return g.hole_falls + g.resets

    def grabbed(self) -> None:
        if not self.has_board:
            return
        with self.session.lock:
            self._drag_epoch = (self.session.generation, self._penalties())
            if self.session.phase in (Phase.READY, Phase.PAUSED):
                self.session.start(time.perf_counter())

    def drag_tilt(self, tx: float, ty: float) -> None:
        if not self.has_board:
            return
        with self.session.lock:
            epoch = (self.session.generation, self._penalties())
            if epoch != self._drag_epoch:
                # The ball was put back on a level board (or a new game began) under the player's
                # hand: carry on from there, rather than snapping back to the tilt of the old grab.
                self._drag_epoch = epoch
                self.tab.view.drag.rebase(self.session.command)
                return
            self.session.set_command(tx, ty)

    # --- from the panel -------------------------------------------------------------------
    def choose_maze(self, label: str) -> None:
        tab = self.tab
        if label == tab.maze_label:
            return
        try:
            maze = tab.catalog.load(label)
            tab.load_maze(label, maze)
        except LabyrinthError as exc:  # the file is missing or not a valid maze
            self._maze_not_loaded(str(exc))
            return
        except Exception as exc:  # building its game or scene failed: the tab stays on the maze in play
            log.exception("tab %s: building maze %s failed", tab.client.client_id, label)
            self._maze_not_loaded(f"{label}: the board could not be built: {one_line(exc)}")
            return
        self.panel.show_maze_message(None)
        self.panel.show_maze(tab.catalog.choices(), label)

    def _maze_not_loaded(self, message: str) -> None:
        self.panel.show_maze_message(message)
        self.panel.show_maze(self.tab.catalog.choices(), self.tab.maze_label)  # back to the maze in play

    def start(self) -> None:
        self.tab.take_board(self)
        self.session.start(time.perf_counter())

    def pause(self) -> None:
        self.session.pause()

    def reset(self) -> None:
        self.tab.take_board(self)
        self.session.reset()
        self.tab.view.clear_marks()

    def set_tilt(self, tx: float, ty: float) -> None:
        """From the sliders: like a push on the board, this starts (or resumes) the game."""
        if not self.has_board:
            return
        with self.session.lock:
            self.session.set_command(tx, ty)
            if self.session.phase in (Phase.READY, Phase.PAUSED):
                self.session.start(time.perf_counter())

    def level(self) -> None:
        self.session.level()

    def save(self, name: str) -> None:
        try:
            player = player_id(name)
        except LabyrinthError as exc:
            self.panel.show_save_message(str(exc), error=True)
            return
        with self.session.lock:
            game = self.session.finished_game()
            if game is None:  # e.g. a second click on Save: the game is already saved
                return
            try:
                entry = self.tab.library.save(game, player)
            except LabyrinthError as exc:  # e.g. a full disk or a maze that cannot be stored: keep the game
                self.panel.show_save_message(str(exc), error=True)
                return
            self.session.discard()
        self._forget_finished()
        self.tab.client.add_notification("Saved", f"{entry.id} ({entry.path})", auto_close_seconds=5.0, color="green")

    def discard(self) -> None:
        self.session.discard()
        self._forget_finished()

    def _forget_finished(self) -> None:
        self.tab.view.clear_marks()
        self._show_finished(False)
