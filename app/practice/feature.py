"""Practice: start sessions on the tab's maze, follow the selected one's curve, compare sessions.

Sessions live in the server's `SessionHub` (`tab.sessions`), not in the tab. The hub tells the
feature which sessions changed; the tab's loop calls `update(now)`, which redraws the panel at
most `UPDATE_HZ` times a second and reads only the games it has not seen yet. Choosing a session
shows its last finished game on the board (`tab.practice_board`), and each newly finished game
of that session replaces it there.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any, Protocol

from app.host import TabHost
from app.play.feature import PlayFeature
from app.play.session import Phase
from app.practice.board import PracticeBoard
from app.practice.curve import SessionCurve, overlay
from app.practice.panel import PracticePanel, session_label, status_text
from labyrinth_core.demos.store import DemoEntry
from labyrinth_core.errors import LabyrinthError
from labyrinth_core.learning.presets import DEFAULT_PRESET
from labyrinth_core.sessions.config import SessionConfig, preset_fields, session_config
from labyrinth_core.sessions.store import SessionRow

UPDATE_HZ = 4  # panel redraws a second at most: a curve that grows a point per game needs no more


def baseline_config(row: SessionRow) -> SessionConfig:
    """The direct Q-learner on the session's maze, with its demonstrations, seed and number of games."""
    fields = row.config.model_dump(
        include={"maze", "games", "seed", "demos_dir", "player", "checkpoint_every", "max_game_seconds"}
    )
    return session_config(**fields, learner="direct", q="tables", demos=None, demo_ids=list(row.demo_ids))


class PracticeTab(TabHost, Protocol):
    """The tab as Practice uses it: also the board of sessions' games and the Play feature (to
    tell whether anyone is playing before a session's game takes the board)."""

    practice_board: PracticeBoard
    play: PlayFeature


class PracticeFeature:
    def __init__(self, tab: PracticeTab) -> None:
        self.tab = tab
        self.hub = tab.sessions
        self.lock = threading.RLock()
        self.selected: int | None = None
        self.curve: SessionCurve | None = None
        self._compared: dict[int, SessionCurve] = {}
        self._dirty = threading.Event()
        self._next_update = 0.0
        self._board_sid: int | None = None  # the session whose game the board replays
        self._board_game = -1  # ... and how many of its games had finished when it was shown
        self._board_waiting = False  # ... and whether it had none to show yet
        self.panel = PracticePanel(tab.client.gui, self)
        self._unsubscribe = self.hub.subscribe(lambda changed: self._dirty.set())
        self._dirty.set()  # the first update lists the sessions already there

    def show_demos(self, entries: list[DemoEntry]) -> None:
        self.panel.show_demos(entries)

    def close(self) -> None:
        """The page is gone; its sessions go on in the server."""
        self._unsubscribe()

    # --- redrawing (the tab's loop) ------------------------------------------------------
    def update(self, now: float) -> None:
        """Redraw what changed since the last time, at most UPDATE_HZ times a second."""
        if now < self._next_update or not self._dirty.is_set():
            return
        self._next_update = now + 1.0 / UPDATE_HZ
        self._dirty.clear()
        try:
            self.refresh()
        except LabyrinthError as exc:  # the database went bad under us: say so, try again at the next change
            self.panel.show_message(str(exc))

    def refresh(self) -> None:
        with self.lock:
            rows = self.hub.rows()
            if self.selected is None and rows:  # a new page opens the newest session (the board stays as it is)
                self.select(max(r.id for r in rows), on_board=False)
                return
            self.panel.show_sessions(rows, self.selected, self.hub.unreadable)
            row = next((r for r in rows if r.id == self.selected), None)
            self.panel.show_selected(row, self._status(row))
            if row is not None and self.curve is not None and self.curve.sid == row.id:
                self.curve.teacher_mean = row.teacher_mean
                if self._grow(self.curve):
                    self.panel.show_curve(self.curve.data())
            grown = False
            for curve in self._compared.values():
                grown |= self._grow(curve)
            if grown:
                self._show_overlay(rows)
            if row is not None:
                self._follow_on_board(row)

    def _grow(self, curve: SessionCurve) -> bool:
        """Add the session's games not yet on `curve`; True if any were. A game row that does not load (a
        damaged database) is named in the page and the curve stays as it was."""
        try:
            return curve.append(self.hub.games(curve.sid, since=curve.games)) > 0
        except (LabyrinthError, ValueError) as exc:
            self.panel.show_message(str(exc))
            return False

    def _status(self, row: SessionRow | None) -> str:
        if self.hub.error is not None:
            return f"the session database cannot be read: {self.hub.error}"
        if row is None:
            return ""
        position = self.hub.service.queue_position(row.id) if row.state == "queued" else None
        return status_text(row, position, self.hub.service.max_running)

    def _show_on_board(self, row: SessionRow) -> None:
        board = self.tab.practice_board
        shown = board.show(row.id)
        self._board_sid, self._board_game, self._board_waiting = row.id, row.games_done, not shown
        self.panel.show_board_note(None if shown else board.message)

    def _follow_on_board(self, row: SessionRow) -> None:
        """A newly finished game of the session on the board replaces the one shown there, unless
        another feature has taken the board (or, while none was shown yet, someone is playing)."""
        if self._board_sid != row.id or row.games_done <= self._board_game:
            return
        board = self.tab.practice_board
        if board.active or (self._board_waiting and self._board_is_idle()):
            self._show_on_board(row)
        elif not self._board_waiting:
            self._board_sid = None  # another feature took the board: leave it there

    def _board_is_idle(self) -> bool:
        play = self.tab.play
        return self.tab.board_holder() is play and play.session.phase is Phase.READY

    def _show_overlay(self, rows: list[SessionRow]) -> None:
        by_id = {r.id: r for r in rows}
        curves = [c for sid, c in sorted(self._compared.items()) if sid in by_id]
        self.panel.show_overlay([session_label(by_id[c.sid]) for c in curves], overlay(curves))

    # --- from the panel -------------------------------------------------------------------
    def start(self, fields: dict[str, Any]) -> None:
        """Queue a session on the tab's maze, its learners set by the preset `fields` names (the default
        if none); bad input is told in the page and nothing is queued."""
        chosen = dict(fields)
        name = chosen.pop("preset", DEFAULT_PRESET)
        try:
            chosen |= preset_fields(name)
            config = session_config(maze=self.tab.maze_label, demos_dir=str(self.tab.library.store.root), **chosen)
        except LabyrinthError as exc:
            self.panel.show_message(str(exc))
            return
        self._submit(config)

    def against_baseline(self) -> None:
        row = self._selected_row()
        if row is None:
            self.panel.show_message("choose a session first")
            return
        try:
            config = baseline_config(row)
        except LabyrinthError as exc:
            self.panel.show_message(str(exc))
            return
        self._submit(config)

    def _submit(self, config: SessionConfig) -> None:
        try:
            sid = self.hub.service.submit(config)
        except LabyrinthError as exc:
            self.panel.show_message(str(exc))
            return
        self.panel.show_message(None)
        self.hub.poll()  # every tab lists it now, not at the next poll
        self.select(sid)

    def select(self, sid: int, on_board: bool = True) -> None:
        """Open a session: its curve, its status, and (`on_board`) its last game on the board."""
        with self.lock:
            row = self.hub.row(sid)
            if row is None:
                self.panel.show_message(f"no session {sid} in {self.hub.db_path}")
                return
            self.selected = sid
            self.curve = SessionCurve(sid, row.teacher_mean)
            self.panel.show_sessions(self.hub.rows(), sid, self.hub.unreadable)
            self.panel.show_selected(row, self._status(row))
            self.panel.show_message(None)
            self._grow(self.curve)
            self.panel.show_curve(self.curve.data())
            if on_board:
                self._show_on_board(row)
            else:
                self._board_sid = None

    def compare(self, sids: list[int]) -> None:
        with self.lock:
            kept = {sid: c for sid, c in self._compared.items() if sid in sids}
            for sid in sids:
                if sid not in kept:
                    row = self.hub.row(sid)
                    kept[sid] = SessionCurve(sid, row.teacher_mean if row else None)
                    self._grow(kept[sid])
            self._compared = kept
            self._show_overlay(self.hub.rows())

    def pause(self) -> None:
        self._act(lambda sid: self.hub.service.pause(sid))

    def resume(self) -> None:
        self._act(lambda sid: self.hub.service.resume(sid))

    def stop(self) -> None:
        self._act(lambda sid: self.hub.service.stop_session(sid))

    def _act(self, action: Callable[[int], object]) -> None:
        sid = self.selected
        if sid is None:
            self.panel.show_message("choose a session first")
            return
        try:
            action(sid)
        except LabyrinthError as exc:
            self.panel.show_message(str(exc))
            return
        self.panel.show_message(None)
        self.hub.poll()
        self.refresh()  # the person sees the press answered at once

    def _selected_row(self) -> SessionRow | None:
        return self.hub.row(self.selected) if self.selected is not None else None
