"""The Practice panel (viser's `client.gui`): start a practice session, follow its learning curve,
pause, resume or stop it, open any session of the server, and compare sessions on one plot.

Each widget's callback sits beside it and calls the Practice feature; the feature pushes the
sessions, the selected one's status and the curves back through the `show_*` methods. Text from
the database (maze paths, failure reasons) is escaped before it reaches markdown.
"""

from __future__ import annotations

import contextlib
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Protocol, get_args

import numpy as np
import viser

from app.gui import MAX_K, MAX_SEED, TwoWayInput, from_user, whole_number
from app.practice.curve import CURVE_SCALES, curve_axes, curve_series, overlay_series
from app.presets import add_preset_dropdown, preset_note
from app.text import escape_markdown
from app.watch.panel import checkbox_label
from labyrinth_core.demos.store import DemoEntry
from labyrinth_core.sessions.config import MAX_SESSION_GAMES, LearnerName, QName
from labyrinth_core.sessions.store import SessionRow, UnreadableSession


class PracticeControls(Protocol):
    """What the Practice panel's widgets call: the Practice feature."""

    def start(self, fields: dict[str, Any]) -> None: ...
    def select(self, sid: int, on_board: bool = True) -> None: ...
    def compare(self, sids: list[int]) -> None: ...
    def pause(self) -> None: ...
    def resume(self) -> None: ...
    def stop(self) -> None: ...
    def against_baseline(self) -> None: ...


INTRO = """\
**Practice**: an agent improves by playing, the one that learned from observation
(*primitives*: the paper's reward, *primitives2*: the direct reward) or the direct Q-learner
(*direct-observed*: first taught by the demonstrations). Sessions run on the server for every
tab: closing this page does not stop them.
"""
RANDOM, CHOSEN = "k at random", "the ones ticked below"
NO_SESSION = "(no sessions yet)"
LISTED = 12  # sessions shown in the list (all of them are in the menu)


def session_label(row: SessionRow) -> str:
    """'#3 · primitives · tables · brio-medium · seed 0' (and ' · paper preset' when it is not the default):
    a session in the menus (plain text)."""
    c = row.config
    maze = Path(c.maze).stem if c.maze.endswith(".json") else c.maze
    q = f" · {c.q}" if c.learner.startswith("primitives") else ""
    return f"#{row.id} · {c.learner}{q} · {maze} · seed {c.seed}{preset_note(c.preset)}"


def ordinal(n: int) -> str:
    suffix = "th" if 10 <= n % 100 <= 20 else {1: "st", 2: "nd", 3: "rd"}.get(n % 10, "th")
    return f"{n}{suffix}"


def status_text(row: SessionRow, position: int | None, max_running: int) -> str:
    """One line: 'running: game 12 of 300', 'queued: 2nd in line (1 session runs at a time)', ..."""
    done, games = row.games_done, row.config.games
    if row.state == "running":
        line = f"running: game {min(done + 1, games)} of {games}"
        if row.request is not None:
            line += f" ({'pausing' if row.request == 'pause' else 'stopping'} after this game)"
    elif row.state == "queued":
        where = f"{ordinal(position)} in line" if position is not None else "waiting for a free slot"
        runs = f"{max_running} session{'s' * (max_running != 1)} run{'s' * (max_running == 1)} at a time"
        line = f"queued: {where} ({runs})"
    elif row.state == "paused":
        line = f"paused after {done} of {games} games"
    elif row.state == "failed":
        line = f"failed: {row.reason or 'no reason given'} ({done} of {games} games kept; Resume goes on from the last checkpoint)"
    elif row.reason == "stopped":
        line = f"stopped after {done} of {games} games"
    else:
        line = f"done: {done} of {games} games"
    if row.reason and row.state == "paused":
        line += f" ({row.reason})"
    return line


def session_list(rows: Sequence[SessionRow], most: int = LISTED, unreadable: Sequence[UnreadableSession] = ()) -> str:
    """Markdown lines for the newest sessions (rows newest first), then those that do not load."""
    if not rows and not unreadable:
        return "No practice sessions yet: choose a learner and press **Start**."
    lines = [f"- **{escape_markdown(session_label(r))}**: {escape_markdown(status_text_short(r))}" for r in rows[:most]]
    if len(rows) > most:
        lines.append(f"- and {len(rows) - most} older ones (all are in the Open menu)")
    lines += [f"- *{escape_markdown(bad)}*" for bad in unreadable]
    return "\n".join(lines)


def status_text_short(row: SessionRow) -> str:
    return f"{row.state}, {row.games_done} of {row.config.games} games"


class DemoPicker:
    """'k at random with a seed, or the ones ticked', as in the Watch panel."""

    def __init__(self, gui: viser.GuiApi) -> None:
        self.gui = gui
        self._boxes: dict[str, viser.GuiCheckboxHandle] = {}
        self._ticked: set[str] = set()
        self.mode = gui.add_dropdown("Learn from", (RANDOM, CHOSEN), initial_value=RANDOM)
        self.k = gui.add_text(
            "k (demonstrations)",
            "5",
            hint=f"how many of this maze's demonstrations to pick at random (seeded), 1 to {MAX_K}",
        )
        self.folder = gui.add_folder("Demonstrations to practise from", expand_by_default=False)
        with self.folder:
            self.none = gui.add_markdown("No demonstrations for this maze yet.")

    def ticked(self) -> list[str]:
        return [i for i, box in self._boxes.items() if box.value]

    def chosen(self) -> bool:
        return self.mode.value == CHOSEN

    def show(self, entries: list[DemoEntry]) -> None:
        for box in self._boxes.values():
            box.remove()
        self._boxes = {}
        self._ticked &= {e.id for e in entries}
        with self.folder:
            for e in sorted(entries, key=lambda e: e.id):
                box = self.gui.add_checkbox(checkbox_label(e), e.id in self._ticked)
                box.on_update(from_user(lambda ev, game_id=e.id: self._tick(game_id)))
                self._boxes[e.id] = box
        self.none.visible = not entries

    def _tick(self, game_id: str) -> None:
        box = self._boxes.get(game_id)
        if box is None:
            return
        if box.value:
            self._ticked.add(game_id)
            self.mode.value = CHOSEN  # ticking a game means: practise from the ticked ones
        else:
            self._ticked.discard(game_id)


class LivePlot:
    """A uPlot in `folder` whose data grows. viser 1.1.1's page never draws the data of a plot that
    was made with none (its scales stay empty), so the plot is made again, in its place, whenever
    it goes from no points to some, or its series change."""

    def __init__(
        self, gui: viser.GuiApi, folder: viser.GuiFolderHandle, series: Sequence[dict[str, Any]], **options: Any
    ) -> None:
        self.gui, self.folder, self.options = gui, folder, options
        self.series = tuple(series)
        self.handle: viser.GuiUplotHandle | None = None
        self._empty = True
        self.show(tuple(np.zeros(0) for _ in self.series))

    @property
    def data(self) -> tuple[np.ndarray, ...]:
        return self.handle.data

    @property
    def visible(self) -> bool:
        return self.handle.visible

    def show(
        self, data: tuple[np.ndarray, ...], series: Sequence[dict[str, Any]] | None = None, visible: bool = True
    ) -> None:
        series = self.series if series is None else tuple(series)
        empty = len(data[0]) == 0
        if self.handle is not None and series == self.series and (empty or not self._empty):
            self.handle.data = data
            self.handle.visible = visible
        else:
            order = None if self.handle is None else self.handle.order
            if self.handle is not None:
                self.handle.remove()
            # (made first in the caller's container, which is `folder`; made again from any thread inside it)
            with self.folder if self.handle is not None else contextlib.nullcontext():
                self.handle = self.gui.add_uplot(data, series, order=order, visible=visible, **self.options)
        self.series, self._empty = series, empty


class PracticePanel:
    def __init__(self, gui: viser.GuiApi, feature: PracticeControls) -> None:
        self.gui = gui
        self.feature = feature
        self._session_ids: dict[str, int] = {}  # menu label -> session id
        self._compare_boxes: dict[int, viser.GuiCheckboxHandle] = {}
        gui.add_markdown(INTRO)
        self.form = gui.add_folder("New session", expand_by_default=True)
        with self.form:
            self.learner = gui.add_dropdown("Learner", get_args(LearnerName), initial_value="primitives")
            self.q = gui.add_dropdown(
                "Q representation",
                get_args(QName),
                initial_value="tables",
                hint="how the primitive learners keep their Q values (the direct learners use tables)",
            )
            self.preset = add_preset_dropdown(gui)
            self.picker = DemoPicker(gui)
            self.seed = gui.add_text("Seed", "0", hint="seeds the pick of demonstrations and every practice game")
            self.games = gui.add_text("Games", "300", hint=f"practice games to play, 1 to {MAX_SESSION_GAMES:,}")
            self.start_button = gui.add_button("Start", icon="player-play", color="green")
            self.start_button.on_click(lambda e: self._start())
        self.message = gui.add_markdown("", visible=False)

        self.opened = gui.add_folder("Session", expand_by_default=True)
        with self.opened:
            self.session = TwoWayInput(
                gui.add_dropdown(
                    "Open", (NO_SESSION,), initial_value=NO_SESSION, hint="every session of the server, newest first"
                ),
                self._pick_session,
            )
            self.status = gui.add_markdown("")
            self.curve = LivePlot(
                gui,
                self.opened,
                curve_series(),
                scales=CURVE_SCALES,
                axes=curve_axes(),
                title="learning curve",
                aspect=1.4,
            )
            self.pause_button = gui.add_button("Pause", icon="player-pause", disabled=True)
            self.pause_button.on_click(lambda e: feature.pause())
            self.resume_button = gui.add_button("Resume", icon="player-play", disabled=True)
            self.resume_button.on_click(lambda e: feature.resume())
            self.stop_button = gui.add_button("Stop", icon="player-stop", color="red", disabled=True)
            self.stop_button.on_click(lambda e: feature.stop())
            self.baseline_button = gui.add_button(
                "Against the baseline",
                icon="scale",
                disabled=True,
                hint="start a direct Q-learning session on the same maze, demonstrations and seed as this one",
            )
            self.baseline_button.on_click(lambda e: feature.against_baseline())
            self.board_note = gui.add_markdown("", visible=False)

        with gui.add_folder("Sessions", expand_by_default=True):
            self.listing = gui.add_markdown(session_list([]))
        self.compare = gui.add_folder("Compare", expand_by_default=False)
        with self.compare:
            gui.add_markdown("Tick sessions to overlay their running averages on one plot.")
            self.compare_picker = gui.add_folder("Sessions to overlay", expand_by_default=True)
            with self.compare_picker:
                self.compare_none = gui.add_markdown("No sessions yet.")
            self.overlay = LivePlot(
                gui,
                self.compare,
                overlay_series(("",)),
                scales={"x": {"time": False}},
                axes=({"label": "game"}, {"label": "running average (s)"}),
                title="running averages",
                aspect=1.4,
            )
            self.overlay.show((np.zeros(0), np.zeros(0)), visible=False)

    # --- from the widgets ---------------------------------------------------------------
    def _start(self) -> None:
        try:
            choice = self.choice()
        except ValueError as exc:  # a box holding something that is not a whole number in its range
            self.show_message(str(exc))
            return
        self.feature.start(choice)

    def choice(self) -> dict[str, Any]:
        """The session the widgets describe (SessionConfig's fields, the maze left to the feature)."""
        fields: dict[str, Any] = {
            "learner": self.learner.value,
            "q": self.q.value,
            "preset": self.preset.value,
            "seed": whole_number(self.seed.value, "The seed", 0, MAX_SEED),
            "games": whole_number(self.games.value, "Games", 1, MAX_SESSION_GAMES),
        }
        if self.picker.chosen():
            fields |= {"demos": None, "demo_ids": self.picker.ticked()}
        else:
            fields |= {"demos": whole_number(self.picker.k.value, "k", 1, MAX_K), "demo_ids": None}
        return fields

    def _pick_session(self, label: str) -> None:
        sid = self._session_ids.get(label)
        if sid is not None:
            self.feature.select(sid)

    # --- state pushed by the feature -----------------------------------------------------
    def show_demos(self, entries: list[DemoEntry]) -> None:
        self.picker.show(entries)

    def show_message(self, text: str | None, error: bool = True) -> None:
        self.message.content = f"**{'Error' if error else 'Note'}:** {escape_markdown(text)}" if text else ""
        self.message.visible = bool(text)

    def show_board_note(self, text: str | None) -> None:
        self.board_note.content = f"*{escape_markdown(text)}*" if text else ""
        self.board_note.visible = bool(text)

    def show_sessions(
        self, rows: Sequence[SessionRow], selected: int | None, unreadable: Sequence[UnreadableSession] = ()
    ) -> None:
        """Every session, newest first: the menu, the list and Compare's boxes."""
        newest = sorted(rows, key=lambda r: r.id, reverse=True)
        labels = {session_label(r): r.id for r in newest}
        if labels != self._session_ids:
            self._session_ids = labels
            self.session.set_options(tuple(labels) or (NO_SESSION,))
        chosen = next((label for label, sid in labels.items() if sid == selected), None)
        if chosen is not None:
            self.session.show(chosen)
        self.listing.content = session_list(newest, unreadable=unreadable)
        if set(self._compare_boxes) != set(labels.values()):
            self._rebuild_compare(newest)

    def _rebuild_compare(self, newest: Sequence[SessionRow]) -> None:
        ticked = {sid for sid, box in self._compare_boxes.items() if box.value}
        for box in self._compare_boxes.values():
            box.remove()
        self._compare_boxes = {}
        with self.compare_picker:
            for r in newest:
                box = self.gui.add_checkbox(session_label(r), r.id in ticked)
                box.on_update(from_user(lambda e: self.feature.compare(self.compared())))
                self._compare_boxes[r.id] = box
        self.compare_none.visible = not newest

    def compared(self) -> list[int]:
        """The ids ticked in Compare, oldest first."""
        return sorted(sid for sid, box in self._compare_boxes.items() if box.value)

    def show_selected(self, row: SessionRow | None, status: str) -> None:
        self.status.content = f"**{escape_markdown(status)}**" if status else ""
        state = row.state if row is not None else None
        self.pause_button.disabled = state not in ("running", "queued") or (row is not None and row.request is not None)
        self.resume_button.disabled = state not in ("paused", "failed")
        self.stop_button.disabled = state is None or state == "done"
        self.baseline_button.disabled = row is None

    def show_curve(self, data: tuple[np.ndarray, ...]) -> None:
        self.curve.show(data)

    def show_overlay(self, labels: Sequence[str], data: tuple[np.ndarray, ...]) -> None:
        """The running averages of the ticked sessions (hidden when none is ticked)."""
        if labels:
            self.overlay.show(data, overlay_series(labels))
        else:  # uPlot needs a y series: an empty one stands in
            self.overlay.show((np.zeros(0), np.zeros(0)), overlay_series(("",)), visible=False)
