"""One browser tab: its game, its board, its panels, and the 60 Hz loop that runs them.

Each tab (a viser client) gets its own `PlaySession`, `BoardView` (client.scene) and
`Controls` (client.gui), and a thread that steps the game on the latest tilt command and
draws it. `close()` (on disconnect) stops that thread; an unsaved game goes with it.
"""

from __future__ import annotations

import logging
import threading
import time
from pathlib import Path
from typing import Any

from labyrinth_core.errors import LabyrinthError
from labyrinth_core.maze import Maze
from labyrinth_core.replay import write_replay_html

from .board_view import BoardView
from .controls import Controls
from .mazes import MazeCatalog
from .playback import Playback
from .recording import DemoLibrary
from .session import Notice, Phase, PlaySession, describe_result, player_id

log = logging.getLogger(__name__)
FRAME_HZ = 60
GUI_HZ = 10  # text and sliders: people cannot read faster, and each update is a message


class Tab:
    def __init__(
        self,
        client: Any,
        maze_label: str,
        maze: Maze,
        catalog: MazeCatalog,
        library: DemoLibrary,
        replays_dir: Path,
    ) -> None:
        self.client = client
        self.catalog = catalog
        self.library = library
        self.replays_dir = replays_dir
        self.maze_label = maze_label
        self.session = PlaySession(maze)
        self.playback: Playback | None = None
        self._replay_id: str | None = None
        self._stop = threading.Event()
        self._gui_due = 0.0
        self._finished_shown = False
        self._demos_dirty = threading.Event()
        self._drag_epoch: tuple[int, int] = (0, 0)
        self.view = BoardView(
            client,
            maze,
            self.session.max_tilt,
            command=lambda: self.session.command,
            on_tilt=self._drag_tilt,
            on_grab=self._grabbed,
        )
        self.controls = Controls(client.gui, self, catalog.choices(), maze_label, self.session.max_tilt)
        self._refresh_demos()
        self._unsubscribe = library.subscribe(self._demos_changed)
        self._thread = threading.Thread(target=self._run, name=f"tab-{client.client_id}", daemon=True)
        self._thread.start()

    # --- life cycle --------------------------------------------------------------------
    @property
    def alive(self) -> bool:
        return self._thread.is_alive()

    def close(self, timeout: float = 2.0) -> None:
        """Stop the loop and forget the tab (an unfinished or unsaved game is dropped)."""
        self._unsubscribe()
        self._stop.set()
        if threading.current_thread() is not self._thread:
            self._thread.join(timeout)

    def _run(self) -> None:
        dt = 1.0 / FRAME_HZ
        last = time.perf_counter()
        deadline = last
        while not self._stop.is_set():
            now = time.perf_counter()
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
            self._refresh_demos()
        pb = self.playback
        if pb is not None:
            pb.advance(wall_dt)
            fr = pb.frame()
            self.view.show(fr.tilt, fr.position)
            if now >= self._gui_due:
                self._gui_due = now + 1.0 / GUI_HZ
                self.controls.show_replay_head(fr.time, pb.playing, self._replay_text(pb, fr))
            return
        for notice in self.session.catch_up(now):
            self._tell(notice)
        snap = self.session.snapshot()
        self.view.show(snap.tilt, snap.position)
        if now >= self._gui_due or snap.phase is Phase.FINISHED and not self._finished_shown:
            self._gui_due = now + 1.0 / GUI_HZ
            self.controls.show_snapshot(snap)
            self._show_finished(snap.phase is Phase.FINISHED)

    def _show_finished(self, finished: bool) -> None:
        if finished and not self._finished_shown:
            res = self.session.result()
            if res is not None:
                self.controls.show_finished(f"You {describe_result(res)}.")
                self._finished_shown = True
        elif not finished and self._finished_shown:
            self.controls.show_finished(None)
            self._finished_shown = False

    def _tell(self, notice: Notice) -> None:
        if notice.where is not None and notice.kind in ("hole", "reset"):
            self.view.mark(notice.kind, notice.where)
        title = {"hole": "Hole", "reset": "No progress", "goal": "Goal!", "gave_up": "Time is up"}[notice.kind]
        color = {"hole": "red", "reset": "orange", "goal": "green", "gave_up": "gray"}[notice.kind]
        auto = 3.0 if notice.kind in ("hole", "reset") else 8.0
        self.client.add_notification(title, f"{notice.message} (clock {notice.clock:.1f} s)", auto_close_seconds=auto, color=color)

    # --- actions from the board --------------------------------------------------------
    def _penalties(self) -> int:
        g = self.session.game
        return g.hole_falls + g.resets

    def _grabbed(self) -> None:
        with self.session.lock:
            self._drag_epoch = (self.session.generation, self._penalties())
            if self.playback is None and self.session.phase in (Phase.READY, Phase.PAUSED):
                self.session.start(time.perf_counter())

    def _drag_tilt(self, tx: float, ty: float) -> None:
        if self.playback is not None:
            return
        with self.session.lock:
            epoch = (self.session.generation, self._penalties())
            if epoch != self._drag_epoch:
                # The ball was put back on a level board (or a new game began) under the player's
                # hand: carry on from there, rather than snapping back to the tilt of the old grab.
                self._drag_epoch = epoch
                self.view.drag.rebase(self.session.command)
                return
            self.session.set_command(tx, ty)

    # --- actions from the panels (TabActions) ------------------------------------------
    def choose_maze(self, label: str) -> None:
        if label == self.maze_label:
            return
        try:
            maze = self.catalog.load(label)
        except LabyrinthError as exc:
            self.controls.show_maze_message(str(exc))
            self.controls.show_maze(self.catalog.choices(), self.maze_label)  # back to the maze in play
            return
        self.controls.show_maze_message(None)
        self._stop_replay()
        self.maze_label = label
        self.session.load_maze(maze)
        self.view.build(maze)
        self.controls.show_maze(self.catalog.choices(), label)
        self._refresh_demos()

    def start(self) -> None:
        self._stop_replay()
        self.session.start(time.perf_counter())

    def pause(self) -> None:
        self.session.pause()

    def reset(self) -> None:
        self._stop_replay()
        self.session.reset()
        self.view.clear_marks()

    def set_tilt(self, tx: float, ty: float) -> None:
        """From the sliders: like a push on the board, this starts (or resumes) the game."""
        if self.playback is None:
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
            self.controls.show_save_message(str(exc), error=True)
            return
        with self.session.lock:
            game = self.session.finished_game()
            if game is None:  # e.g. a second click on Save: the game is already saved
                return
            try:
                entry = self.library.save(game, player)
            except LabyrinthError as exc:  # e.g. a full disk or a maze that cannot be stored: keep the game
                self.controls.show_save_message(str(exc), error=True)
                return
            self.session.discard()
        self.view.clear_marks()
        self._show_finished(False)
        self.client.add_notification("Saved", f"{entry.id} ({entry.path})", auto_close_seconds=5.0, color="green")

    def discard(self) -> None:
        self.session.discard()
        self.view.clear_marks()
        self._show_finished(False)

    def replay(self, game_id: str) -> None:
        try:
            game = self.library.load(game_id, self.session.maze)
        except LabyrinthError as exc:
            self.controls.show_demo_message(str(exc), error=True)
            return
        self.session.pause()
        pb = Playback(game)
        pb.play()
        self._replay_id = game_id
        self.view.clear_marks()
        self.controls.show_demo_message(None)
        self.controls.show_replay(f"Replaying {game_id}", pb.duration)
        self.playback = pb

    def replay_toggle(self) -> None:
        pb = self.playback
        if pb is not None:
            pb.pause() if pb.playing else pb.play()

    def replay_speed(self, speed: float) -> None:
        if self.playback is not None:
            self.playback.set_speed(speed)

    def replay_seek(self, t: float) -> None:
        if self.playback is not None:
            self.playback.seek(t)

    def replay_stop(self) -> None:
        self._stop_replay()

    def _stop_replay(self) -> None:
        if self.playback is None:
            return
        self.playback = None
        self._replay_id = None
        self.controls.show_replay(None)
        self.view.clear_marks()

    def _replay_text(self, pb: Playback, fr: Any) -> str:
        meta = pb.game.meta
        return (
            f"**{meta.player.split(':', 1)[-1]}** · {self._replay_id}\n\n"
            f"clock {fr.clock:.1f} s (play {fr.time:.1f} of {pb.duration:.1f} s) · "
            f"{fr.hole_falls} falls · {fr.resets} resets"
        )

    def delete(self, game_id: str) -> None:
        if self._replay_id == game_id:
            self._stop_replay()
        try:
            path = self.library.delete(game_id, self.session.maze.name)
        except LabyrinthError as exc:
            self.controls.show_demo_message(f"{exc} (it may have been deleted already; the list is refreshed)", error=True)
            self._refresh_demos()
            return
        self.controls.show_demo_message(f"deleted {path}")

    def export(self, game_id: str) -> None:
        try:
            game = self.library.load(game_id, self.session.maze)
            info = write_replay_html(game, self.session.maze, self.replays_dir / f"{game_id}.html")
        except LabyrinthError as exc:
            self.controls.show_demo_message(str(exc), error=True)
            return
        self.controls.show_demo_message(
            f"wrote {info.path} ({info.frames} frames, {info.bytes / 1024:.0f} KiB): open it in a browser, no server needed"
        )
        self.client.send_file_download(info.path.name, info.path.read_bytes())

    # --- the demonstration list ---------------------------------------------------------
    def _demos_changed(self, maze_name: str) -> None:
        if maze_name == self.session.maze.name:
            self._demos_dirty.set()  # redrawn by the tab's own loop, not the saver's thread

    def _refresh_demos(self) -> None:
        try:
            entries = self.library.entries(self.session.maze)
        except LabyrinthError as exc:
            self.controls.show_demo_message(str(exc), error=True)
            entries = []
        self.controls.show_demos(entries)
