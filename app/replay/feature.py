"""Replay (the Demonstrations panel): this maze's saved games, replayed on the board, exported as
self-contained HTML pages, or deleted. A replay has the board until it is stopped or another
feature takes it; the tab's loop moves its play head on the wall clock."""

from __future__ import annotations

from app.demo_labels import player_name
from app.host import GuiClock, TabHost
from app.replay.panel import DemosPanel
from app.replay.playback import Playback, ReplayFrame
from app.text import escape_markdown
from labyrinth_core.demos.store import DemoEntry
from labyrinth_core.errors import LabyrinthError
from labyrinth_core.viz.replay import write_replay_html


class ReplayFeature:
    def __init__(self, tab: TabHost) -> None:
        self.tab = tab
        self.playback: Playback | None = None
        self._replay_id: str | None = None
        self.panel = DemosPanel(tab.client.gui, self)

    @property
    def active(self) -> bool:
        return self.playback is not None

    def release(self) -> None:
        """Another feature takes the board (or the maze changes): the replay stops."""
        self.stop()

    def show_demos(self, entries: list[DemoEntry]) -> None:
        self.panel.show_demos(entries)

    def frame(self, now: float, wall_dt: float, gui: GuiClock) -> None:
        pb = self.playback
        if pb is None:
            return
        pb.advance(wall_dt)
        fr = pb.frame()
        self.tab.view.show(fr.tilt, fr.position)
        if gui.due(now):
            self.panel.show_replay_head(fr.time, pb.playing, self._head_text(pb, fr))

    def _head_text(self, pb: Playback, fr: ReplayFrame) -> str:
        return (
            f"**{escape_markdown(player_name(pb.game.meta))}** · {escape_markdown(self._replay_id)}\n\n"
            f"clock {fr.clock:.1f} s (play {fr.time:.1f} of {pb.duration:.1f} s) · "
            f"{fr.hole_falls} falls · {fr.resets} resets"
        )

    # --- from the panel -------------------------------------------------------------------
    def replay(self, game_id: str) -> None:
        tab = self.tab
        try:
            game = tab.library.load(game_id, tab.maze)
        except LabyrinthError as exc:
            self.panel.show_demo_message(str(exc), error=True)
            return
        tab.take_board(self)
        pb = Playback(game)
        pb.play()
        self._replay_id = game_id
        tab.view.clear_marks()
        self.panel.show_demo_message(None)
        self.panel.show_replay(f"Replaying {game_id}", pb.duration)
        self.playback = pb

    def toggle(self) -> None:
        pb = self.playback
        if pb is not None:
            pb.pause() if pb.playing else pb.play()

    def set_speed(self, speed: float) -> None:
        if self.playback is not None:
            self.playback.set_speed(speed)

    def seek(self, t: float) -> None:
        if self.playback is not None:
            self.playback.seek(t)

    def stop(self) -> None:
        if self.playback is None:
            return
        self.playback = None
        self._replay_id = None
        self.panel.show_replay(None)
        self.tab.view.clear_marks()

    def delete(self, game_id: str) -> None:
        tab = self.tab
        if self._replay_id == game_id:
            self.stop()
        try:
            path = tab.library.delete(game_id, tab.maze.name)
        except LabyrinthError as exc:
            self.panel.show_demo_message(f"{exc} (it may have been deleted already; the list is refreshed)", error=True)
            tab.refresh_demos()
            return
        self.panel.show_demo_message(f"deleted {path}")

    def export(self, game_id: str) -> None:
        tab = self.tab
        try:
            game = tab.library.load(game_id, tab.maze)
            info = write_replay_html(game, tab.maze, tab.replays_dir / f"{game_id}.html")
        except LabyrinthError as exc:
            self.panel.show_demo_message(str(exc), error=True)
            return
        self.panel.show_demo_message(
            f"wrote {info.path} ({info.frames} frames, {info.bytes / 1024:.0f} KiB): open it in a browser, no server needed"
        )
        tab.client.send_file_download(info.path.name, info.path.read_bytes())
