"""The Segmentation panel (viser's `client.gui`): pick a demonstration of this maze and see its primitives.

Each widget's callback sits beside it and calls the Segmentation feature, which segments the game
and draws the overlay on the board; this panel shows the legend, a summary, the table of
instances and, on request, the Figure-3 picture.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

import numpy as np
import viser

from app.demo_labels import outcome, player_name
from app.gui import from_user
from app.segmentation.overlay import LAYERS
from app.text import escape_markdown
from labyrinth_core.demos.store import DemoEntry


class SegmentationControls(Protocol):
    """What the Segmentation panel's widgets call: the Segmentation feature."""

    def show(self, game_id: str) -> None: ...
    def hide(self) -> None: ...
    def set_layer(self, layer: str, visible: bool) -> None: ...
    def figure(self, game_id: str) -> None: ...


INTRO = """\
The paper's Figure 3 for one demonstration, on the board: the **raw trajectory**, the
**wall contacts** found from what an observer sees (thick), a **symbol where each primitive
starts** and a dot at its **subgoal** (the state the next primitive starts from).
"""
LAYER_LABELS = {
    "trajectory": "Raw trajectory",
    "contacts": "Wall contacts",
    "starts": "Primitive starts",
    "subgoals": "Subgoals",
}


def demo_id_choices(entries: list[DemoEntry]) -> dict[str, str]:
    """Menu label -> demonstration id, labels led by the id (for picking a game to study)."""
    out: dict[str, str] = {}
    for e in entries:
        out[f"{e.id} · {player_name(e.meta)} · {outcome(e)} · {e.meta.result.hole_falls} falls"] = e.id
    return out


class SegmentationPanel:
    def __init__(self, gui: viser.GuiApi, feature: SegmentationControls) -> None:
        self.feature = feature
        self._ids: dict[str, str] = {}
        self.shown: str | None = None  # the game id whose overlay is on the board
        gui.add_markdown(INTRO)
        self.pick = gui.add_dropdown("Game to segment", ("",), disabled=True)
        self.pick.on_update(from_user(lambda e: self._picked()))
        self.show_button = gui.add_button("Show segmentation", icon="chart-dots-3", color="green", disabled=True)
        self.show_button.on_click(lambda e: self._with_pick(feature.show))
        self.hide_button = gui.add_button("Hide segmentation", icon="eye-off", visible=False)
        self.hide_button.on_click(lambda e: feature.hide())
        self.message = gui.add_markdown("", visible=False)
        self.result = gui.add_folder("Primitives", visible=False)
        with self.result:
            self.summary = gui.add_markdown("")
            self.legend = gui.add_html("")
            self.layers = {}
            for layer in LAYERS:
                box = gui.add_checkbox(LAYER_LABELS[layer], True)
                box.on_update(from_user(lambda e, layer=layer: feature.set_layer(layer, self.layers[layer].value)))
                self.layers[layer] = box
            with gui.add_folder("Instances", expand_by_default=True):
                self.table = gui.add_markdown("")
            self.figure_button = gui.add_button("Figure 3 picture", icon="photo")
            self.figure_button.on_click(lambda e: self._figure())
            self.figure = gui.add_image(np.full((8, 8, 3), 255, np.uint8), label="Figure 3", visible=False)

    def _picked(self) -> None:
        if self.shown is not None:  # the overlay follows the menu
            self._with_pick(self.feature.show)

    def _with_pick(self, act: Callable[[str], None]) -> None:
        game_id = self._ids.get(self.pick.value)
        if game_id is None:
            self.show_message("Pick a demonstration first.")
            return
        act(game_id)

    def _figure(self) -> None:
        if self.shown is not None:
            self.figure_button.disabled = True
            try:
                self.feature.figure(self.shown)
            finally:
                self.figure_button.disabled = False

    # --- state pushed by the tab ------------------------------------------------------
    def show_demos(self, entries: list[DemoEntry]) -> None:
        self._ids = demo_id_choices(entries)
        labels = list(self._ids)
        if labels:
            keep = self.pick.value if self.pick.value in self._ids else labels[0]
            self.pick.options = tuple(labels)
            self.pick.value = keep
        else:
            self.pick.options = ("no demonstrations for this maze yet",)
        self.pick.disabled = self.show_button.disabled = not labels

    def show_message(self, text: str | None) -> None:
        self.message.content = f"**Error:** {escape_markdown(text)}" if text else ""
        self.message.visible = bool(text)

    def show_result(self, game_id: str, summary: str, legend: str, table: str) -> None:
        self.shown = game_id
        self.show_message(None)
        self.summary.content = summary
        self.legend.content = legend
        self.table.content = table
        for box in self.layers.values():
            box.value = True
        self.figure.visible = False
        self.result.visible = True
        self.hide_button.visible = True

    def show_hidden(self) -> None:
        self.shown = None
        self.result.visible = False
        self.hide_button.visible = False
        self.figure.visible = False

    def show_figure(self, image: np.ndarray) -> None:
        self.figure.image = image
        self.figure.visible = True
