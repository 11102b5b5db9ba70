"""One browser tab: its game, its board, its panels, and the 60 Hz loop that runs them.

Each tab (a viser client) gets its own `PlaySession`, `BoardView` (client.scene) and
`Controls` (client.gui), and a thread that steps the game on the latest tilt command and
draws it. `close()` (on disconnect) stops that thread; an unsaved game goes with it.

The board shows one of three things: a replay (Demonstrations), the agent's game (Watch),
or the tab's own game (Play), in that order. The Segmentation overlay lies on top of any of
them until it is hidden or the maze changes. The agent's game is stepped by the same loop,
so a tab that closes stops its agent with it.
"""

from __future__ import annotations

import logging
import threading
import time
from pathlib import Path
from typing import Any

from labyrinth_core.errors import LabyrinthError
from labyrinth_core.sim.maze import Maze
from labyrinth_core.viz.replay import write_replay_html
from labyrinth_core.segmentation import Segmentation, segment_game
from labyrinth_core.viz.overlay import overlay_data

from app.board_view import BoardView
from app.controls import Controls
from app.mazes import MazeCatalog
from app.playback import Playback
from app.recording import DemoLibrary
from app.segmentation_view import SegmentationOverlay, figure3_image, instances_table, legend_html, summary_text
from app.session import Notice, Phase, PlaySession, describe_result, player_id
from app.watch import AgentBuilder, AgentRun, WatchChoice, choose_demos, watch_text
from app.watch_view import AgentMarks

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
        # Segmentation: the overlay on the board and the segmented game it shows
        self._seg_lock = threading.RLock()
        self.seg_overlay: SegmentationOverlay | None = None
        self._seg: tuple[str, Segmentation] | None = None
        # Watch: the agent's game on the board; `_watch_gen` counts Watch/Stop presses, so an
        # agent whose building finishes after a Stop (or another Watch) is dropped
        self._watch_lock = threading.RLock()
        self.builder = AgentBuilder(library)
        self.watch_run: AgentRun | None = None
        self.agent_marks: AgentMarks | None = None
        self._watch_gen = 0
        self._watch_done_shown = False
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
        with self._watch_lock:  # the page is gone: drop the agent's game without drawing anything
            self._watch_gen += 1
            self.watch_run = None
            self.agent_marks = None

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
        with self._watch_lock:
            run = self.watch_run
            if run is not None:
                self._watch_frame(run, now)
                return
        for notice in self.session.catch_up(now):
            self._tell(notice)
        snap = self.session.snapshot()
        self.view.show(snap.tilt, snap.position)
        if now >= self._gui_due or snap.phase is Phase.FINISHED and not self._finished_shown:
            self._gui_due = now + 1.0 / GUI_HZ
            self.controls.show_snapshot(snap)
            self._show_finished(snap.phase is Phase.FINISHED)

    def _watch_frame(self, run: AgentRun, now: float) -> None:
        for notice in run.catch_up(now):
            self._tell_agent(notice)
        fr = run.frame()
        self.view.show(fr.tilt, fr.position)
        if self.agent_marks is not None and self.agent_marks.show(fr):
            self.client.flush()
        if now >= self._gui_due or fr.done and not self._watch_done_shown:
            self._gui_due = now + 1.0 / GUI_HZ
            self._watch_done_shown = fr.done
            self.controls.watch.show_status(watch_text(run, fr))

    def _tell_agent(self, notice: Notice) -> None:
        if notice.where is not None and notice.kind in ("hole", "reset"):
            self.view.mark(notice.kind, notice.where)
        title, color = {
            "hole": ("Agent: hole", "red"),
            "reset": ("Agent: no progress", "orange"),
            "goal": ("Agent: goal!", "green"),
            "gave_up": ("Agent: time is up", "gray"),
            "failed": ("Agent stopped", "red"),
        }[notice.kind]
        auto = 3.0 if notice.kind in ("hole", "reset") else 8.0
        text = f"{notice.message} (clock {notice.clock:.1f} s)"
        self.client.add_notification(title, text, auto_close_seconds=auto, color=color)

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
        if self.watch_run is not None:  # the agent has the board
            return
        with self.session.lock:
            self._drag_epoch = (self.session.generation, self._penalties())
            if self.playback is None and self.session.phase in (Phase.READY, Phase.PAUSED):
                self.session.start(time.perf_counter())

    def _drag_tilt(self, tx: float, ty: float) -> None:
        if self.playback is not None or self.watch_run is not None:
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
        with self._watch_lock, self._seg_lock:
            self._watch_gen += 1
            self._end_watch()
            self._remove_segmentation()
            self.maze_label = label
            self.session.load_maze(maze)
            self.view.build(maze)
        self.controls.show_maze(self.catalog.choices(), label)
        self._refresh_demos()

    def start(self) -> None:
        self._stop_replay()
        self._end_watch()
        self.session.start(time.perf_counter())

    def pause(self) -> None:
        self.session.pause()

    def reset(self) -> None:
        self._stop_replay()
        self._end_watch()
        self.session.reset()
        self.view.clear_marks()

    def set_tilt(self, tx: float, ty: float) -> None:
        """From the sliders: like a push on the board, this starts (or resumes) the game."""
        if self.playback is None and self.watch_run is None:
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
        self._end_watch()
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

    # --- Segmentation (SegmentationActions) ---------------------------------------------
    def seg_show(self, game_id: str) -> None:
        panel = self.controls.segmentation
        maze = self.session.maze
        try:
            game = self.library.load(game_id, maze)
            seg = segment_game(game, maze, game_id=game.id)
        except LabyrinthError as exc:
            panel.show_message(str(exc))
            return
        data = overlay_data(seg)
        with self._seg_lock:
            if maze is not self.session.maze or self.view.board is None:  # the maze changed meanwhile
                return
            self._remove_segmentation()
            self.seg_overlay = SegmentationOverlay(self.client.scene, self.view.board, data)
            self._seg = (game_id, seg)
            self._update_path()
        self.client.flush()
        summary = summary_text(data, game_id, seg.elapsed_ms)
        panel.show_result(game_id, summary, legend_html(data), instances_table(data, maze))

    def seg_hide(self) -> None:
        with self._seg_lock:
            self._remove_segmentation()

    def seg_layer(self, layer: str, visible: bool) -> None:
        with self._seg_lock:
            if self.seg_overlay is not None:
                self.seg_overlay.set_visible(layer, visible)

    def seg_figure(self, game_id: str) -> None:
        with self._seg_lock:
            seg = self._seg[1] if self._seg is not None and self._seg[0] == game_id else None
        if seg is None:
            return
        image = figure3_image(self.session.maze, seg, f"{game_id} on {self.session.maze.name}")
        self.controls.segmentation.show_figure(image)

    def _update_path(self) -> None:
        # The marked path is left out under the overlays, as in the paper's Figure 3: its blue is Roll Off Wall's.
        self.view.show_path(self.seg_overlay is None and self.agent_marks is None)

    def _remove_segmentation(self) -> None:
        if self.seg_overlay is not None:
            self.seg_overlay.remove()
            self.seg_overlay = None
            self._update_path()
        self._seg = None
        self.controls.segmentation.show_hidden()

    # --- Watch the agent (WatchActions) --------------------------------------------------
    def watch(self, choice: WatchChoice) -> None:
        panel = self.controls.watch
        maze = self.session.maze
        try:
            demos = choose_demos(self.library.entries(maze), choice)
        except LabyrinthError as exc:
            panel.show_message(str(exc))
            return
        self._stop_replay()
        self.session.pause()
        with self._watch_lock:
            self._watch_gen += 1
            gen = self._watch_gen
            self._end_watch()
        panel.show_message(None)
        n = len(demos)
        panel.show_status(f"**Learning** from {n} demonstration{'s' * (n != 1)}: {', '.join(e.id for e in demos)} …")
        try:
            agent = self.builder.build(maze, demos)  # segments the games and fits the action generator
        except LabyrinthError as exc:
            with self._watch_lock:
                if gen == self._watch_gen:
                    panel.show_status("")
                    panel.show_message(str(exc))
            return
        with self._watch_lock:
            stale = gen != self._watch_gen or self._stop.is_set() or maze is not self.session.maze
            if stale or self.view.board is None:
                return  # stopped, restarted, closed or on another maze while the agent was being built
            run = AgentRun(maze, agent, [e.id for e in demos], seed=choice.seed, speed=panel.speed_value())
            self.view.clear_marks()
            self.agent_marks = AgentMarks(self.client, self.view.board, run.memory_positions())
            self._update_path()
            self._watch_done_shown = False
            self.watch_run = run
            panel.show_running(True)

    def watch_stop(self) -> None:
        with self._watch_lock:
            self._watch_gen += 1
            stopped = self.watch_run is not None
            self._end_watch()
        self.controls.watch.show_status("Stopped: the board is yours again." if stopped else "")

    def watch_speed(self, speed: float) -> None:
        with self._watch_lock:
            if self.watch_run is not None:
                self.watch_run.set_speed(speed, time.perf_counter())

    def _end_watch(self) -> None:
        with self._watch_lock:
            if self.watch_run is None and self.agent_marks is None:
                return
            self.watch_run = None
            if self.agent_marks is not None:
                self.agent_marks.remove()
                self.agent_marks = None
                self._update_path()
            self.view.clear_marks()
            self.controls.watch.show_running(False)
