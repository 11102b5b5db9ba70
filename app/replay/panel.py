"""The Demonstrations panel (viser's `client.gui`): this maze's games, and Replay, Export replay
page and Delete… for the one picked, with the replay's own controls. Each widget's callback sits
beside it and calls the Replay feature; the feature pushes state back through the `show_*` methods."""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

import viser
from viser._gui_handles import GuiModalHandle  # viser 1.1.1 exports no name for it

from app.demo_labels import outcome, played_at, player_name
from app.gui import TwoWayInput, from_user, parse_speed, speed_label
from app.replay.playback import SPEEDS
from app.text import escape_markdown
from labyrinth_core.demos.store import BadFile, DemoEntry


class ReplayControls(Protocol):
    """What the Demonstrations panel's widgets call: the Replay feature."""

    def replay(self, game_id: str) -> None: ...
    def export(self, game_id: str) -> None: ...
    def delete(self, game_id: str) -> None: ...
    def toggle(self) -> None: ...
    def set_speed(self, speed: float) -> None: ...
    def seek(self, t: float) -> None: ...
    def stop(self) -> None: ...


def demo_label(entry: DemoEntry) -> str:
    falls = entry.meta.result.hole_falls
    return f"{player_name(entry.meta)} · {outcome(entry)} · {falls} falls · {played_at(entry)}"


def demo_choices(entries: list[DemoEntry]) -> dict[str, str]:
    """Menu label -> demonstration id, in the entries' order (labels made unique with the id)."""
    out: dict[str, str] = {}
    for e in entries:
        label = demo_label(e)
        if label in out:
            label = f"{label} ({e.id})"
        out[label] = e.id
    return out


def demo_table(entries: list[DemoEntry]) -> str:
    if not entries:
        return "No demonstrations for this maze yet: play a game and save it."
    rows = ["| player | time | falls | resets | played |", "|---|---:|---:|---:|---|"]
    for e in entries:
        r = e.meta.result
        t = f"{r.time:.1f} s" if r.completed else f"({r.time:.0f} s, gave up)"
        player, played = escape_markdown(player_name(e.meta)), escape_markdown(played_at(e))
        rows.append(f"| {player} | {t} | {r.hole_falls} | {r.resets} | {played} |")
    return f"{len(entries)} demonstration{'s' * (len(entries) != 1)}:\n\n" + "\n".join(rows)


def skipped_text(skipped: list[BadFile], most: int = 5) -> str:
    """Markdown naming the files of this maze's folder that could not be listed, and why ('' if none)."""
    if not skipped:
        return ""
    n = len(skipped)
    lines = [f"**Skipped {n} unreadable file{'s' * (n != 1)}** (`labyrinth demos validate` says more):", ""]
    lines += [f"- {escape_markdown(b.path.name)}: {escape_markdown(b.reason)}" for b in skipped[:most]]
    if n > most:
        lines.append(f"- and {n - most} more")
    return "\n".join(lines)


class DemosPanel:
    def __init__(self, gui: viser.GuiApi, replay: ReplayControls) -> None:
        self.gui = gui
        self.replay = replay
        self._demo_ids: dict[str, str] = {}  # dropdown label -> demonstration id
        self._confirm: GuiModalHandle | None = None
        self.demo_list = gui.add_markdown("")
        self.skipped = gui.add_markdown("", visible=False)
        self.demo_pick = gui.add_dropdown("Demonstration", ("",), visible=False)
        self.demo_buttons = [
            gui.add_button("Replay", icon="player-play", visible=False),
            gui.add_button("Export replay page", icon="file-export", visible=False),
            gui.add_button("Delete…", icon="trash", color="red", visible=False),
        ]
        for button, act in zip(self.demo_buttons, (replay.replay, replay.export, self._ask_delete)):
            button.on_click(lambda e, act=act: self._with_pick(act))
        self.replay_folder = gui.add_folder("Replay", visible=False)
        with self.replay_folder:
            self.replay_status = gui.add_markdown("")
            self.replay_play = gui.add_button("Pause replay", icon="player-pause")
            self.replay_play.on_click(lambda e: replay.toggle())
            self.replay_speed = gui.add_dropdown("Speed", tuple(speed_label(s) for s in SPEEDS), initial_value="1×")
            self.replay_speed.on_update(from_user(lambda e: replay.set_speed(parse_speed(self.replay_speed.value))))
            self.replay_time = TwoWayInput(gui.add_slider("Time (s)", 0.0, 1.0, 0.01, 0.0), replay.seek)
            self.replay_stop = gui.add_button("Stop replay", icon="player-stop")
            self.replay_stop.on_click(lambda e: replay.stop())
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
            self.gui.add_markdown(
                f"**{escape_markdown(label)}**\n\nThe game file is removed from disk; this cannot be undone."
            )
            yes = self.gui.add_button("Delete", color="red", icon="trash")
            no = self.gui.add_button("Cancel")

        def close() -> None:
            if self._confirm is modal:
                self._confirm = None
            if not modal.closed:
                modal.close()

        yes.on_click(lambda e: (close(), self.replay.delete(game_id)))
        no.on_click(lambda e: close())

    # --- state pushed by the feature ----------------------------------------------------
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

    def show_skipped(self, skipped: list[BadFile]) -> None:
        self.skipped.content = skipped_text(skipped)
        self.skipped.visible = bool(skipped)

    def show_demo_message(self, text: str | None, error: bool = False) -> None:
        if not text:
            self.demo_message.visible = False
            return
        self.demo_message.content = f"**{'Error' if error else 'Done'}:** {escape_markdown(text)}"
        self.demo_message.visible = True

    def show_replay(self, title: str | None, duration: float = 1.0) -> None:
        """The replay controls for a newly loaded game, or hide them (None)."""
        if title is None:
            self.replay_folder.visible = False
            return
        self.replay_time.handle.max = max(duration, 0.01)
        self.replay_time.show(0.0)
        self.replay_status.content = escape_markdown(title)
        self.replay_folder.visible = True

    def show_replay_head(self, t: float, playing: bool, text: str) -> None:
        self.replay_time.show(round(min(t, self.replay_time.handle.max), 2))
        self.replay_play.label = "Pause replay" if playing else "Play replay"
        self.replay_status.content = text
