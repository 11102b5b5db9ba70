"""The GUI side of one tab: the Play, Demonstrations, Segmentation and Watch panels (viser's `client.gui`).

Widgets only: every callback forwards to the tab's `TabActions` (implemented by
`app.tab.Tab`), and the tab pushes state back through the `show_*` methods. Values set
from Python fire viser's update callbacks too, with `event.client` None: those are ignored.
More panels add a builder to `PANELS`; the Segmentation and Watch panels live in their own
modules (`segmentation_panel`, `watch_panel`) and are reached as `controls.segmentation` and
`controls.watch`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, Protocol

from labyrinth_core.demos.store import DemoEntry

from app.playback import SPEEDS
from app.segmentation_panel import SegmentationActions, SegmentationPanel
from app.session import Phase, Snapshot
from app.watch_panel import WatchActions, WatchPanel

HOW_TO_PLAY = """\
**Grab the board and push it** towards where the marble should roll: the board tilts as
you drag and stays tilted when you let go, like the knobs of the real game. The sliders
below do the same; *Level the board* puts it flat. Dragging empty space turns the camera.

A fall into a hole, or 15 s without progress along the blue path, moves the marble on
and adds 10 s. At the gold ring, save your game as a demonstration or discard it.
"""


class TabActions(SegmentationActions, WatchActions, Protocol):
    def choose_maze(self, label: str) -> None: ...
    def start(self) -> None: ...
    def pause(self) -> None: ...
    def reset(self) -> None: ...
    def set_tilt(self, tx: float, ty: float) -> None: ...
    def level(self) -> None: ...
    def save(self, name: str) -> None: ...
    def discard(self) -> None: ...
    def replay(self, game_id: str) -> None: ...
    def replay_toggle(self) -> None: ...
    def replay_speed(self, speed: float) -> None: ...
    def replay_seek(self, t: float) -> None: ...
    def replay_stop(self) -> None: ...
    def delete(self, game_id: str) -> None: ...
    def export(self, game_id: str) -> None: ...


def _user(fn: Callable[..., None]) -> Callable[[Any], None]:
    """Wrap an on_update callback so that values set from Python do not echo back as actions."""

    def cb(event: Any) -> None:
        if event.client is not None:
            fn(event)

    return cb


def demo_label(entry: DemoEntry) -> str:
    r = entry.meta.result
    who = entry.meta.player.split(":", 1)[-1]
    when = entry.meta.created[:16].replace("T", " ")
    done = f"{r.time:.1f} s" if r.completed else f"gave up {r.time:.0f} s"
    return f"{who} · {done} · {r.hole_falls} falls · {when}"


def demo_choices(entries: list[DemoEntry]) -> dict[str, str]:
    """Menu label -> demonstration id, in the entries' order (labels made unique with the id)."""
    out: dict[str, str] = {}
    for e in entries:
        label = demo_label(e)
        if label in out:
            label = f"{label} ({e.id})"
        out[label] = e.id
    return out


def demo_id_choices(entries: list[DemoEntry]) -> dict[str, str]:
    """Menu label -> demonstration id, labels led by the id (for picking a game to study)."""
    out: dict[str, str] = {}
    for e in entries:
        r = e.meta.result
        done = f"{r.time:.1f} s" if r.completed else f"gave up {r.time:.0f} s"
        out[f"{e.id} · {e.meta.player.split(':', 1)[-1]} · {done} · {r.hole_falls} falls"] = e.id
    return out


def demo_table(entries: list[DemoEntry]) -> str:
    if not entries:
        return "No demonstrations for this maze yet: play a game and save it."
    rows = ["| player | time | falls | resets | played |", "|---|---:|---:|---:|---|"]
    for e in entries:
        r = e.meta.result
        t = f"{r.time:.1f} s" if r.completed else f"({r.time:.0f} s, gave up)"
        rows.append(
            f"| {e.meta.player.split(':', 1)[-1]} | {t} | {r.hole_falls} | {r.resets} | "
            f"{e.meta.created[:16].replace('T', ' ')} |"
        )
    return f"{len(entries)} demonstration{'s' * (len(entries) != 1)}:\n\n" + "\n".join(rows)


class Controls:
    segmentation: SegmentationPanel
    watch: WatchPanel

    def __init__(self, gui: Any, actions: TabActions, maze_choices: list[str], maze_label: str, max_tilt: float) -> None:
        self.gui = gui
        self.actions = actions
        self.max_tilt_deg = math.degrees(max_tilt)
        self._demo_ids: dict[str, str] = {}  # dropdown label -> demonstration id
        self._confirm: Any = None
        gui.set_panel_label("Labyrinth")
        self.tabs = gui.add_tab_group()
        for title, icon, build in PANELS:
            with self.tabs.add_tab(title, icon):
                build(self, maze_choices, maze_label)

    # --- the Play panel ---------------------------------------------------------------
    def _build_play(self, maze_choices: list[str], maze_label: str) -> None:
        gui, a = self.gui, self.actions
        self.maze = gui.add_dropdown("Maze", tuple(maze_choices), initial_value=maze_label)
        self.maze.on_update(_user(lambda e: a.choose_maze(self.maze.value)))
        self.maze_message = gui.add_markdown("", visible=False)
        self.status = gui.add_markdown("")
        self.start_button = gui.add_button("Start", icon="player-play", color="green")
        self.start_button.on_click(lambda e: a.start())
        self.pause_button = gui.add_button("Pause", icon="player-pause", disabled=True)
        self.pause_button.on_click(lambda e: a.pause())
        self.reset_button = gui.add_button("Reset", icon="refresh")
        self.reset_button.on_click(lambda e: a.reset())
        with gui.add_folder("Tilt"):
            m = round(self.max_tilt_deg, 1)
            self.tilt_x = gui.add_slider("Tilt x (°)", -m, m, 0.1, 0.0, hint="+ rolls the marble to the right")
            self.tilt_y = gui.add_slider("Tilt y (°)", -m, m, 0.1, 0.0, hint="+ rolls the marble away from you")
            for s in (self.tilt_x, self.tilt_y):
                s.on_update(_user(lambda e: a.set_tilt(math.radians(self.tilt_x.value), math.radians(self.tilt_y.value))))
            self.level_button = gui.add_button("Level the board", icon="arrows-horizontal")
            self.level_button.on_click(lambda e: a.level())
        self.save_folder = gui.add_folder("Save this game", visible=False)
        with self.save_folder:
            self.result = gui.add_markdown("")
            self.player = gui.add_text("Player name", "", hint="letters, digits, spaces, '_', '.', '-'; up to 40")
            self.save_button = gui.add_button("Save demonstration", icon="device-floppy", color="green")
            self.save_button.on_click(lambda e: a.save(self.player.value))
            self.discard_button = gui.add_button("Discard", icon="trash")
            self.discard_button.on_click(lambda e: a.discard())
            self.save_message = gui.add_markdown("", visible=False)
        with gui.add_folder("How to play", expand_by_default=False):
            gui.add_markdown(HOW_TO_PLAY)

    # --- the Demonstrations panel -----------------------------------------------------
    def _build_demos(self, maze_choices: list[str], maze_label: str) -> None:
        gui, a = self.gui, self.actions
        self.demo_list = gui.add_markdown("")
        self.demo_pick = gui.add_dropdown("Demonstration", ("",), visible=False)
        self.demo_buttons = [
            gui.add_button("Replay", icon="player-play", visible=False),
            gui.add_button("Export replay page", icon="file-export", visible=False),
            gui.add_button("Delete…", icon="trash", color="red", visible=False),
        ]
        for button, act in zip(self.demo_buttons, (a.replay, a.export, self._ask_delete)):
            button.on_click(lambda e, act=act: self._with_pick(act))
        self.replay_folder = gui.add_folder("Replay", visible=False)
        with self.replay_folder:
            self.replay_status = gui.add_markdown("")
            self.replay_play = gui.add_button("Pause replay", icon="player-pause")
            self.replay_play.on_click(lambda e: a.replay_toggle())
            self.replay_speed = gui.add_dropdown("Speed", tuple(f"{s:g}×" for s in SPEEDS), initial_value="1×")
            self.replay_speed.on_update(_user(lambda e: a.replay_speed(float(self.replay_speed.value.rstrip("×")))))
            self.replay_time = gui.add_slider("Time (s)", 0.0, 1.0, 0.01, 0.0)
            self.replay_time.on_update(_user(lambda e: a.replay_seek(self.replay_time.value)))
            self.replay_stop = gui.add_button("Stop replay", icon="player-stop")
            self.replay_stop.on_click(lambda e: a.replay_stop())
        self.demo_message = gui.add_markdown("", visible=False)

    def _with_pick(self, act: Callable[[str], None]) -> None:
        game_id = self._demo_ids.get(self.demo_pick.value)
        if game_id is None:
            self.show_demo_message("Pick a demonstration first.", error=True)
            return
        act(game_id)

    def _ask_delete(self, game_id: str) -> None:
        label = self.demo_pick.value
        if self._confirm is not None:
            self._confirm.close()
        with self.gui.add_modal("Delete this demonstration?") as modal:
            self._confirm = modal
            self.gui.add_markdown(f"**{label}**\n\nThe game file is removed from disk; this cannot be undone.")
            yes = self.gui.add_button("Delete", color="red", icon="trash")
            no = self.gui.add_button("Cancel")

        def close() -> None:
            if self._confirm is modal:
                self._confirm = None
            if not modal.closed:
                modal.close()

        yes.on_click(lambda e: (close(), self.actions.delete(game_id)))
        no.on_click(lambda e: close())

    # --- state pushed by the tab ------------------------------------------------------
    def show_snapshot(self, snap: Snapshot) -> None:
        label = {
            Phase.READY: "**Ready**: drag the board or press Start.",
            Phase.RUNNING: "**Playing**",
            Phase.PAUSED: "**Paused**",
            Phase.FINISHED: "**Game over**",
        }[snap.phase]
        pens = snap.hole_falls + snap.resets
        self.status.content = (
            f"{label}\n\n### {snap.clock:5.1f} s\n\n"
            f"play {snap.play_time:.1f} s + {pens} × 10 s · {snap.hole_falls} falls · {snap.resets} resets"
        )
        self.start_button.label = "Resume" if snap.phase is Phase.PAUSED else "Start"
        self.start_button.disabled = snap.phase not in (Phase.READY, Phase.PAUSED)
        self.pause_button.disabled = snap.phase is not Phase.RUNNING
        self.tilt_x.value = round(math.degrees(snap.command[0]), 1)
        self.tilt_y.value = round(math.degrees(snap.command[1]), 1)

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
        self.save_message.content = f"**{'Not saved' if error else 'Saved'}:** {text}"
        self.save_message.visible = True

    def show_maze_message(self, text: str | None) -> None:
        self.maze_message.content = f"**Maze not loaded:** {text}" if text else ""
        self.maze_message.visible = bool(text)

    def show_maze(self, choices: list[str], label: str) -> None:
        self.maze.options = tuple(choices)
        self.maze.value = label

    def show_demos(self, entries: list[DemoEntry]) -> None:
        self.demo_list.content = demo_table(entries)
        self._demo_ids = demo_choices(entries)
        labels = list(self._demo_ids)
        keep = self.demo_pick.value if self.demo_pick.value in self._demo_ids else None
        if labels:
            self.demo_pick.options = tuple(labels)
            self.demo_pick.value = keep or labels[0]
        for w in (self.demo_pick, *self.demo_buttons):
            w.visible = bool(labels)
        self.segmentation.show_demos(entries)
        self.watch.show_demos(entries)

    def show_demo_message(self, text: str | None, error: bool = False) -> None:
        if not text:
            self.demo_message.visible = False
            return
        self.demo_message.content = f"**{'Error' if error else 'Done'}:** {text}"
        self.demo_message.visible = True

    def show_replay(self, title: str | None, duration: float = 1.0) -> None:
        """The replay controls for a newly loaded game, or hide them (None)."""
        if title is None:
            self.replay_folder.visible = False
            return
        self.replay_time.max = max(duration, 0.01)
        self.replay_time.value = 0.0
        self.replay_status.content = title
        self.replay_folder.visible = True

    def show_replay_head(self, t: float, playing: bool, text: str) -> None:
        self.replay_time.value = round(min(t, self.replay_time.max), 2)
        self.replay_play.label = "Pause replay" if playing else "Play replay"
        self.replay_status.content = text


def _build_segmentation(controls: Controls, maze_choices: list[str], maze_label: str) -> None:
    controls.segmentation = SegmentationPanel(controls.gui, controls.actions, demo_id_choices)


def _build_watch(controls: Controls, maze_choices: list[str], maze_label: str) -> None:
    controls.watch = WatchPanel(controls.gui, controls.actions)


# (title, icon, builder): the tab group's panels, in order. (Four titles with icons do not fit
# on one row of the panel: the tabs have none.)
PANELS: list[tuple[str, str | None, Callable[[Controls, list[str], str], None]]] = [
    ("Play", None, Controls._build_play),
    ("Demonstrations", None, Controls._build_demos),
    ("Segmentation", None, _build_segmentation),
    ("Watch", None, _build_watch),
]
