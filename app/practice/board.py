"""The board's side of Practice: a session's last finished game replayed on the tab's board, in a
loop at 1x, with the memory's experiences coloured by how practice scaled them.

`show(sid)` reads the session's last game from the database (cheap) and takes the board at once;
practice's scaling of the experiences (`experience_scales`, which rebuilds the session's learner
from its demonstrations and newest checkpoint: tenths of a second) is worked out in a thread of
its own and drawn when it is ready, so the tab's 60 Hz loop never waits for it. It is kept per
(session, checkpoint) and worked out again only when a newer checkpoint exists. `_generation`
counts shows and releases, so colours that arrive after the board was let go are dropped.
"""

from __future__ import annotations

import logging
import threading

import numpy as np
import viser

from app.board.shapes import at_height
from app.host import GuiClock, TabHost
from app.practice.trajectory import GameLoop, scale_colours, scale_counts
from app.text import escape_markdown
from labyrinth_core.errors import LabyrinthError
from labyrinth_core.sessions.runner import experience_scales
from labyrinth_core.sessions.store import SessionStore
from labyrinth_core.sim.maze import load_maze

log = logging.getLogger(__name__)
Z_EXPERIENCES = 0.0012  # m above the field: over the holes and the path, under the ball
POINT_SIZE = 0.0032
NO_GAME = "no game finished yet"
LEGEND = (
    "Experiences in memory, coloured by practice: **green** brought nearer (chosen more often), "
    "grey unchanged, **red** pushed farther."
)


class PracticeBoard:
    def __init__(self, tab: TabHost, note_order: float) -> None:
        """`note_order`: the viser order of the Practice panel's note about the board, the legend's place."""
        self.tab = tab
        self.lock = threading.RLock()
        self.message: str | None = None  # why nothing is shown, for the panel
        self.sid: int | None = None  # the session whose game is shown
        self.game: int | None = None  # ... which game (0-based)
        self.loop: GameLoop | None = None
        self.points: viser.PointCloudHandle | None = None  # the coloured experiences (a point cloud under the board)
        self.scales: tuple[np.ndarray, np.ndarray] | None = None  # (positions, factors) drawn
        self._scales_cache: dict[tuple[int, int], tuple[np.ndarray, np.ndarray] | None] = {}
        self._maze_hashes: dict[str, str] = {}  # a session's maze (name or file) -> its geometry hash
        self._generation = 0
        self._workers: list[threading.Thread] = []
        # the legend line sits in the Practice panel just below the panel's note about the board
        # (viser orders widgets by a counter that grows by 1 a widget)
        self.legend = tab.client.gui.add_markdown("", visible=False, order=note_order + 0.5)

    @property
    def active(self) -> bool:
        return self.loop is not None

    # --- showing a session ---------------------------------------------------------------
    def show(self, sid: int) -> bool:
        """Replay session `sid`'s last finished game on the board; False (and `message` says why) if
        there is none, or it cannot be replayed on this tab's board."""
        tab = self.tab
        store = tab.sessions.store()
        try:
            row = store.get(sid)
            last = store.last_game(sid)
            if last is None:
                return self._refuse(NO_GAME)
            if self._geometry(row.config.maze) != tab.maze.geometry_hash():
                return self._refuse(
                    f"session {sid} practised on the maze {row.config.maze}; "
                    f"the board shows {tab.maze.name}: pick that maze in Play to see its games"
                )
            game, arrays = last
            loop = GameLoop(arrays)
            checkpoint = store.checkpoint(sid) if row.config.is_primitive else None
        except LabyrinthError as exc:
            return self._refuse(str(exc))
        key = (sid, 0 if checkpoint is None else checkpoint.games)
        tab.take_board(self)
        with self.lock:
            self._end()
            self._generation += 1
            generation = self._generation
            self.sid, self.game, self.loop, self.message = sid, game, loop, None
            primitive = row.config.is_primitive
            if primitive and key in self._scales_cache:
                self._draw_scales(self._scales_cache[key])
            elif primitive:
                worker = threading.Thread(
                    target=self._work_out_scales,
                    args=(key, generation),
                    name=f"practice-board-{tab.client.client_id}",
                    daemon=True,
                )
                self._workers = [w for w in self._workers if w.is_alive()] + [worker]
                worker.start()
            self._show_legend(row.config.is_primitive)
        return True

    def _geometry(self, maze: str) -> str:
        """The geometry hash of a session's maze (loaded once: `show` runs in the tab's loop)."""
        known = self._maze_hashes.get(maze)
        if known is None:
            known = self._maze_hashes[maze] = load_maze(maze).geometry_hash()
        return known

    def _refuse(self, why: str) -> bool:
        with self.lock:
            self.message = why
        return False

    def _work_out_scales(self, key: tuple[int, int], generation: int) -> None:
        sid = key[0]
        try:
            with SessionStore(self.tab.sessions.db_path) as store:  # this thread's own connection
                scales = experience_scales(store, sid)
        except LabyrinthError as exc:
            with self.lock:
                if generation == self._generation:
                    self.message = f"the experiences of session {sid} cannot be coloured: {exc}"
                    self._show_legend(True)
            return
        except Exception:  # a bug must not pass silently, nor take the tab down
            log.exception("practice board: session %s's experience scales failed", sid)
            return
        with self.lock:
            self._scales_cache = {key: scales}  # one session's newest checkpoint is all a board needs
            if generation == self._generation and not self.tab.closed:
                self._draw_scales(scales)
                self._show_legend(True)

    def _draw_scales(self, scales: tuple[np.ndarray, np.ndarray] | None) -> None:
        board = self.tab.view.board
        if scales is None or board is None:
            return
        positions, factors = scales
        if self.points is not None:
            self.points.remove()
        self.points = self.tab.client.scene.add_point_cloud(
            f"{board.prefix}/practice_experiences",
            at_height(positions, Z_EXPERIENCES),
            colors=scale_colours(factors),
            point_size=POINT_SIZE,
            point_shape="circle",
            point_shading="flat",
            precision="float32",
        )
        self.scales = scales

    def _show_legend(self, primitive: bool) -> None:
        lines = [
            f"**On the board:** session {self.sid}'s game {(self.game or 0) + 1}, its last finished, replayed at 1×."
        ]
        if not primitive:
            lines.append("A direct Q-learning session keeps no experiences to colour.")
        elif self.scales is not None:
            nearer, same, farther = scale_counts(self.scales[1])
            lines.append(f"{LEGEND} ({nearer} nearer, {same} unchanged, {farther} farther)")
        elif self.message:
            lines.append(f"*{escape_markdown(self.message)}*")
        else:
            lines.append("Colouring the experiences by practice's scaling …")
        self.legend.content = "\n\n".join(lines)
        self.legend.visible = True

    # --- the tab's loop -----------------------------------------------------------------
    def frame(self, now: float, gui: GuiClock) -> bool:
        """Step the replay and draw it; False when nothing is shown (the board is free)."""
        with self.lock:
            loop = self.loop
            if loop is None:
                return False
            tilt, ball = loop.at(now)
        self.tab.view.show(tilt, ball)
        return True

    # --- letting go ---------------------------------------------------------------------
    def release(self) -> None:
        """Another feature takes the board (or the maze changes)."""
        with self.lock:
            self._generation += 1
            self._end()

    def close(self) -> None:
        """The page is gone: forget the replay without drawing anything."""
        with self.lock:
            self._generation += 1
            self.loop = self.points = self.scales = None

    def _end(self) -> None:
        if self.points is not None:
            self.points.remove()
        self.loop = self.points = self.scales = None
        self.sid = self.game = None
        if self.legend.visible:
            self.legend.visible = False
