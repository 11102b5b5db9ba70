"""One browser tab: its board, its five features, and the 60 Hz loop that runs them.

Each tab (a viser client) gets its own `BoardView` (client.scene), its panels (client.gui) and
a thread that, about 60 times a second, gives the frame to whichever feature has the board: a
replay (Demonstrations), the agent's game (Watch), a practice session's game (Practice), or the
tab's own game (Play), in that order. A feature that takes the board (`take_board`) makes the
others let go of it. The Practice panel is redrawn from the same loop when the server's sessions
(`tab.sessions`, shared by every tab) change. The Segmentation overlay lies on top of any of
them until it is hidden or the maze changes.
`close()` (on disconnect) stops the thread; an unsaved game goes with it.
"""

from __future__ import annotations

import logging
import threading
import time
from collections import deque
from pathlib import Path

import viser

from app.board.framing import CameraPose
from app.board.view import BoardView
from app.host import BoardHolder, GuiClock
from app.mazes import MazeCatalog
from app.play.feature import PlayFeature
from app.play.session import PlaySession
from app.practice.board import PracticeBoard
from app.practice.feature import PracticeFeature
from app.recording import DemoLibrary
from app.replay.feature import ReplayFeature
from app.segmentation.feature import SegmentationFeature
from app.sessions import SessionHub
from app.watch.feature import WatchFeature
from labyrinth_core.errors import LabyrinthError
from labyrinth_core.sim.maze import Maze

log = logging.getLogger(__name__)
FRAME_HZ = 60
FRAMES_KEPT = 1200  # the start times of the last 20 s of frames, to measure the loop's pacing


class Tab:
    """The tab of one viser client; its features see it as an `app.host.TabHost`."""

    def __init__(
        self,
        client: viser.ClientHandle,
        maze_label: str,
        maze: Maze,
        catalog: MazeCatalog,
        library: DemoLibrary,
        replays_dir: Path,
        sessions: SessionHub,
        initial_camera: CameraPose | None = None,
    ) -> None:
        self.client = client
        self.sessions = sessions
        self.catalog = catalog
        self.library = library
        self.replays_dir = replays_dir
        self.maze_label = maze_label
        self._stop = threading.Event()
        self._demos_dirty = threading.Event()
        self._gui = GuiClock()
        self.frame_starts: deque[float] = deque(maxlen=FRAMES_KEPT)  # perf_counter() at each frame
        session = PlaySession(maze)
        self.view = BoardView(
            client,
            maze,
            session.max_tilt,
            command=lambda: session.command,
            on_tilt=lambda tx, ty: self.play.drag_tilt(tx, ty),
            on_grab=lambda: self.play.grabbed(),
            initial_camera=initial_camera,
        )
        client.gui.set_panel_label("Labyrinth")
        # (Four titles with icons do not fit on one row of the panel: the tabs have none.)
        panels = client.gui.add_tab_group()
        with panels.add_tab("Play"):
            self.play = PlayFeature(self, session, catalog.choices(), maze_label)
        with panels.add_tab("Demonstrations"):
            self.replay = ReplayFeature(self)
        with panels.add_tab("Segmentation"):
            self.segmentation = SegmentationFeature(self)
        with panels.add_tab("Watch"):
            self.watch = WatchFeature(self)
        with panels.add_tab("Practice"):
            self.practice = PracticeFeature(self)
            self.practice_board = PracticeBoard(self, self.practice.panel.board_note.order)
        self.refresh_demos()
        self._unsubscribe = library.subscribe(self._demos_changed)
        self._thread = threading.Thread(target=self._run, name=f"tab-{client.client_id}", daemon=True)
        self._thread.start()

    @property
    def maze(self) -> Maze:
        return self.play.session.maze

    # --- life cycle --------------------------------------------------------------------
    @property
    def alive(self) -> bool:
        return self._thread.is_alive()

    @property
    def closed(self) -> bool:
        return self._stop.is_set()

    def close(self, timeout: float = 2.0) -> None:
        """Stop the loop and forget the tab (an unfinished or unsaved game is dropped)."""
        self._unsubscribe()
        self._stop.set()
        if threading.current_thread() is not self._thread:
            self._thread.join(timeout)
        self.watch.close()
        self.practice.close()
        self.practice_board.close()

    def _run(self) -> None:
        dt = 1.0 / FRAME_HZ
        last = time.perf_counter()
        deadline = last
        while not self._stop.is_set():
            now = time.perf_counter()
            self.frame_starts.append(now)
            try:
                self._frame(now, now - last)
            except Exception:
                if self._stop.is_set():  # the client went away while we drew
                    break
                log.exception("tab %s: frame failed", self.client.client_id)
            last = now
            deadline += dt
            if deadline < now:  # fell behind (a slow frame): do not try to catch up on drawing
                deadline = now + dt
            self._stop.wait(max(0.0, deadline - time.perf_counter()))

    def _frame(self, now: float, wall_dt: float) -> None:
        if self._demos_dirty.is_set():
            self._demos_dirty.clear()
            self.refresh_demos()
        if self.replay.active:
            self.replay.frame(now, wall_dt, self._gui)
        elif not self.watch.frame(now, self._gui) and not self.practice_board.frame(now, self._gui):
            self.play.frame(now, self._gui)
        self.practice.update(now)

    # --- the board, between features ---------------------------------------------------
    def board_holder(self) -> ReplayFeature | WatchFeature | PracticeBoard | PlayFeature:
        """The feature whose game the board shows."""
        if self.replay.active:
            return self.replay
        if self.watch.active:
            return self.watch
        if self.practice_board.active:
            return self.practice_board
        return self.play

    def take_board(self, feature: BoardHolder) -> None:
        """`feature` shows its game on the board from now on: the others let go of it."""
        for other in (self.replay, self.watch, self.practice_board, self.play):
            if other is not feature:
                other.release()

    def load_maze(self, label: str, maze: Maze) -> None:
        """Play on another maze: every feature lets go of the board, which is drawn afresh.

        If the board's scene or the new game cannot be built, the board of the maze in play is
        drawn again, its game goes on, and the error is raised for the caller to tell."""
        previous = self.maze
        self.replay.release()
        self.practice_board.release()
        with self.watch.lock, self.segmentation.lock:
            self.watch.forget()
            self.segmentation.remove()
            try:
                self.view.build(maze)
                self.play.session.load_maze(maze)
            except Exception:
                self.view.build(previous)
                raise
            self.maze_label = label
        self.refresh_demos()

    # --- the demonstration list ---------------------------------------------------------
    def _demos_changed(self, maze_name: str) -> None:
        if maze_name == self.maze.name:
            self._demos_dirty.set()  # redrawn by the tab's own loop, not the saver's thread

    def refresh_demos(self) -> None:
        try:
            entries, skipped = self.library.listing(self.maze)
        except LabyrinthError as exc:
            self.replay.panel.show_demo_message(str(exc), error=True)
            entries, skipped = [], []
        self.replay.panel.show_skipped(skipped)
        for feature in (self.replay, self.segmentation, self.watch, self.practice):
            feature.show_demos(entries)
