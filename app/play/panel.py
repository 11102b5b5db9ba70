"""The Play panel (viser's `client.gui`): the maze menu, the clock, Start / Pause / Reset, the tilt
sliders and the form that saves a finished game. Each widget's callback sits beside it and calls
the Play feature; the feature pushes state back through the `show_*` methods."""

from __future__ import annotations

import math
from typing import Protocol

import viser

from app.gui import TwoWayInput, from_user
from app.play.session import Phase, Snapshot
from app.text import escape_markdown


class PlayControls(Protocol):
    """What the Play panel's widgets call: the Play feature."""

    def choose_maze(self, label: str) -> None: ...
    def start(self) -> None: ...
    def pause(self) -> None: ...
    def reset(self) -> None: ...
    def set_tilt(self, tx: float, ty: float) -> None: ...
    def level(self) -> None: ...
    def save(self, name: str) -> None: ...
    def discard(self) -> None: ...


HOW_TO_PLAY = """\
**Grab the board and push it** towards where the marble should roll: the board tilts as
you drag and stays tilted when you let go, like the knobs of the real game. The sliders
below do the same; *Level the board* puts it flat. Dragging empty space turns the camera.

A fall into a hole, or 15 s without progress along the blue path, moves the marble on
and adds 10 s. At the gold ring, save your game as a demonstration or discard it.
"""
PHASE_LABELS = {
    Phase.READY: "**Ready**: drag the board or press Start.",
    Phase.RUNNING: "**Playing**",
    Phase.PAUSED: "**Paused**",
    Phase.FINISHED: "**Game over**",
}


class PlayPanel:
    def __init__(
        self, gui: viser.GuiApi, play: PlayControls, maze_choices: list[str], maze_label: str, max_tilt: float
    ) -> None:
        self.maze = gui.add_dropdown("Maze", tuple(maze_choices), initial_value=maze_label)
        self.maze.on_update(from_user(lambda e: play.choose_maze(self.maze.value)))
        self.maze_message = gui.add_markdown("", visible=False)
        self.status = gui.add_markdown("")
        self.start_button = gui.add_button("Start", icon="player-play", color="green")
        self.start_button.on_click(lambda e: play.start())
        self.pause_button = gui.add_button("Pause", icon="player-pause", disabled=True)
        self.pause_button.on_click(lambda e: play.pause())
        self.reset_button = gui.add_button("Reset", icon="refresh")
        self.reset_button.on_click(lambda e: play.reset())
        with gui.add_folder("Tilt"):
            m = round(math.degrees(max_tilt), 1)
            self.tilt_x = TwoWayInput(
                gui.add_slider("Tilt x (°)", -m, m, 0.1, 0.0, hint="+ rolls the marble to the right"),
                lambda x: play.set_tilt(math.radians(x), math.radians(self.tilt_y.value)),
            )
            self.tilt_y = TwoWayInput(
                gui.add_slider("Tilt y (°)", -m, m, 0.1, 0.0, hint="+ rolls the marble away from you"),
                lambda y: play.set_tilt(math.radians(self.tilt_x.value), math.radians(y)),
            )
            self.level_button = gui.add_button("Level the board", icon="arrows-horizontal")
            self.level_button.on_click(lambda e: play.level())
        self.save_folder = gui.add_folder("Save this game", visible=False)
        with self.save_folder:
            self.result = gui.add_markdown("")
            self.player = gui.add_text("Player name", "", hint="letters, digits, spaces, '_', '.', '-'; up to 40")
            self.save_button = gui.add_button("Save demonstration", icon="device-floppy", color="green")
            self.save_button.on_click(lambda e: play.save(self.player.value))
            self.discard_button = gui.add_button("Discard", icon="trash")
            self.discard_button.on_click(lambda e: play.discard())
            self.save_message = gui.add_markdown("", visible=False)
        with gui.add_folder("How to play", expand_by_default=False):
            gui.add_markdown(HOW_TO_PLAY)

    # --- state pushed by the feature ----------------------------------------------------
    def show_snapshot(self, snap: Snapshot) -> None:
        pens = snap.hole_falls + snap.resets
        self.status.content = (
            f"{PHASE_LABELS[snap.phase]}\n\n### {snap.clock:5.1f} s\n\n"
            f"play {snap.play_time:.1f} s + {pens} × 10 s · {snap.hole_falls} falls · {snap.resets} resets"
        )
        self.start_button.label = "Resume" if snap.phase is Phase.PAUSED else "Start"
        self.start_button.disabled = snap.phase not in (Phase.READY, Phase.PAUSED)
        self.pause_button.disabled = snap.phase is not Phase.RUNNING
        self.tilt_x.show(round(math.degrees(snap.command[0]), 1))
        self.tilt_y.show(round(math.degrees(snap.command[1]), 1))

    def show_finished(self, text: str | None) -> None:
        """The save form with the result, or hide it (None)."""
        if text is None:
            self.save_folder.visible = False
            self.save_message.visible = False
            return
        self.result.content = text
        self.save_message.visible = False
        self.save_folder.visible = True

    def show_save_message(self, text: str, error: bool) -> None:
        self.save_message.content = f"**{'Not saved' if error else 'Saved'}:** {escape_markdown(text)}"
        self.save_message.visible = True

    def show_maze_message(self, text: str | None) -> None:
        self.maze_message.content = f"**Maze not loaded:** {escape_markdown(text)}" if text else ""
        self.maze_message.visible = bool(text)

    def show_maze(self, choices: list[str], label: str) -> None:
        self.maze.options = tuple(choices)
        self.maze.value = label
