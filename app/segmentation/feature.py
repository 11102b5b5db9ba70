"""Segmentation: the paper's Figure 3 of one demonstration, on the tab's board and in the panel.

The overlay lies on top of whatever has the board (a replay, the agent, the player's game) until
it is hidden or the maze changes; while it is shown, the marked path is hidden.
"""

from __future__ import annotations

import threading

from app.host import TabHost
from app.segmentation.overlay import SegmentationOverlay
from app.segmentation.panel import SegmentationPanel
from app.segmentation.report import figure3_image, instances_table, legend_html, summary_text
from labyrinth_core.demos.store import DemoEntry
from labyrinth_core.errors import LabyrinthError
from labyrinth_core.segmentation import Segmentation, segment_game
from labyrinth_core.viz.overlay import overlay_data

PATH_COVER = "segmentation"


class SegmentationFeature:
    def __init__(self, tab: TabHost) -> None:
        self.tab = tab
        self.lock = threading.RLock()
        self.overlay: SegmentationOverlay | None = None
        self.segmented: tuple[str, Segmentation] | None = None  # (game id, its segmentation) on the board
        self.panel = SegmentationPanel(tab.client.gui, self)

    def show_demos(self, entries: list[DemoEntry]) -> None:
        self.panel.show_demos(entries)

    def show(self, game_id: str) -> None:
        tab = self.tab
        maze = tab.maze
        try:
            game = tab.library.load(game_id, maze)
            seg = segment_game(game, maze, game_id=game.id)
        except LabyrinthError as exc:
            self.panel.show_message(str(exc))
            return
        data = overlay_data(seg)
        with self.lock:
            if maze is not tab.maze or tab.view.board is None:  # the maze changed meanwhile
                return
            self.remove()
            self.overlay = SegmentationOverlay(tab.client.scene, tab.view.board, data)
            self.segmented = (game_id, seg)
            tab.view.cover_path(PATH_COVER, True)
        tab.client.flush()
        summary = summary_text(data, game_id, seg.elapsed_ms)
        self.panel.show_result(game_id, summary, legend_html(data), instances_table(data, maze))

    def hide(self) -> None:
        with self.lock:
            self.remove()

    def set_layer(self, layer: str, visible: bool) -> None:
        with self.lock:
            if self.overlay is not None:
                self.overlay.set_visible(layer, visible)

    def figure(self, game_id: str) -> None:
        with self.lock:
            seg = self.segmented[1] if self.segmented is not None and self.segmented[0] == game_id else None
        if seg is None:
            return
        maze = self.tab.maze
        self.panel.show_figure(figure3_image(maze, seg, f"{game_id} on {maze.name}"))

    def remove(self) -> None:
        """Take the overlay off the board (for Hide, another game, or another maze)."""
        with self.lock:
            if self.overlay is not None:
                self.overlay.remove()
                self.overlay = None
                self.tab.view.cover_path(PATH_COVER, False)
            self.segmented = None
            self.panel.show_hidden()
