"""The Watch panel (viser's `client.gui`): pick the agent (learned from observation, or a practice
session's), pick demonstrations, press Watch, see the agent's primitive.

Each widget's callback sits beside it and calls the Watch feature, which builds (or loads) the
agent and runs its game; this panel turns the widgets into a `WatchChoice` or a session id and
shows the status the feature pushes.
"""

from __future__ import annotations

from typing import Protocol

import viser

from app.gui import MAX_K, MAX_SEED, from_user, parse_speed, speed_label, whole_number
from app.presets import add_preset_dropdown
from app.text import escape_markdown
from app.watch.practised import OBSERVATION, session_label
from app.watch.run import WATCH_SPEEDS, WatchChoice
from labyrinth_core.demos.store import DemoEntry
from labyrinth_core.sessions.store import SessionRow


class WatchControls(Protocol):
    """What the Watch panel's widgets call: the Watch feature."""

    def watch(self, choice: WatchChoice) -> None: ...
    def watch_session(self, sid: int, seed: int) -> None: ...
    def set_speed(self, speed: float) -> None: ...
    def stop(self) -> None: ...


INTRO = """\
The agent **learns from observation**: it segments the demonstrations into primitives, keeps
them in memory, and plays by picking the primitive of the nearest stored experience, a
subgoal averaged over the nearest of that type, and commands learned from how the
demonstrators performed that primitive. On the board: the **subgoal** (ring, in the
primitive's colour), the **experiences it came from** (dots, with a line to their own
subgoal) and the whole memory (small grey dots).

Or pick a **practice session** as the agent: its player at the session's newest checkpoint plays,
learning frozen. A primitive session's agent shows its primitives as above; a direct Q-learning
session's plays greedily from its table, with no marks.
"""
RANDOM, CHOSEN = "k at random", "the ones ticked below"


def checkbox_label(e: DemoEntry) -> str:
    r = e.meta.result
    done = f"{r.time:.1f} s" if r.completed else "gave up"
    return f"{e.id} · {done} · {r.hole_falls} falls"


class WatchPanel:
    def __init__(self, gui: viser.GuiApi, watch: WatchControls) -> None:
        self.gui = gui
        self.feature = watch
        self._boxes: dict[str, viser.GuiCheckboxHandle] = {}  # demonstration id -> checkbox
        self._ticked: set[str] = set()
        self._session_ids: dict[str, int] = {}  # agent menu label -> practice session id
        gui.add_markdown(INTRO)
        self.agent = gui.add_dropdown(
            "Agent",
            (OBSERVATION,),
            initial_value=OBSERVATION,
            hint="the agent learned from the demonstrations below, or a practice session's "
            "player at its newest checkpoint (sessions on this maze)",
        )
        self.agent.on_update(from_user(lambda e: self._agent_changed()))
        self.preset = add_preset_dropdown(gui)
        self.mode = gui.add_dropdown("Learn from", (RANDOM, CHOSEN), initial_value=RANDOM)
        # Text boxes the panel checks itself (whole_number): viser's number boxes clamp and drop characters silently.
        self.k = gui.add_text(
            "k (demonstrations)",
            "2",
            hint=f"how many of this maze's finished demonstrations to pick at random, 1 to {MAX_K}",
        )
        self.seed = gui.add_text("Seed", "0", hint="seeds the random pick and the agent's command noise")
        self.picker = gui.add_folder("Demonstrations to learn from", expand_by_default=False)
        with self.picker:
            self.none = gui.add_markdown("No demonstrations for this maze yet.")
        self.speed = gui.add_dropdown("Watch speed", tuple(speed_label(s) for s in WATCH_SPEEDS), initial_value="1×")
        self.speed.on_update(from_user(lambda e: watch.set_speed(self.speed_value())))
        self.watch_button = gui.add_button("Watch", icon="eye", color="green")
        self.watch_button.on_click(lambda e: self._watch())
        self.stop_button = gui.add_button("Stop", icon="player-stop", disabled=True)
        self.stop_button.on_click(lambda e: watch.stop())
        self.status = gui.add_markdown("")
        self.message = gui.add_markdown("", visible=False)

    def speed_value(self) -> float:
        return parse_speed(self.speed.value)

    def choice(self) -> WatchChoice:
        ids = tuple(i for i, box in self._boxes.items() if box.value)
        return WatchChoice(
            mode="chosen" if self.mode.value == CHOSEN else "random",
            k=whole_number(self.k.value, "k", 1, MAX_K),
            seed=whole_number(self.seed.value, "The seed", 0, MAX_SEED),
            ids=ids,
            preset=self.preset.value,
        )

    def session(self) -> int | None:
        """The practice session picked as the agent; None: the agent learned from observation."""
        return self._session_ids.get(self.agent.value)

    def _agent_changed(self) -> None:
        from_observation = self.session() is None
        for widget in (self.preset, self.mode, self.k, self.picker):
            widget.visible = from_observation  # a practised agent's settings and demonstrations are its session's

    def _watch(self) -> None:
        sid = self.session()
        if sid is not None:
            try:
                seed = whole_number(self.seed.value, "The seed", 0, MAX_SEED)
            except ValueError as exc:
                self.show_message(str(exc))
                return
            self.feature.watch_session(sid, seed)
            return
        try:
            choice = self.choice()
        except ValueError as exc:  # k or the seed not a whole number in its range: said, nothing started
            self.show_message(str(exc))
            return
        self.feature.watch(choice)

    def _ticked_changed(self, game_id: str) -> None:
        box = self._boxes.get(game_id)
        if box is None:
            return
        if box.value:
            self._ticked.add(game_id)
            self.mode.value = CHOSEN  # ticking a game means: learn from the ticked ones
        else:
            self._ticked.discard(game_id)

    # --- state pushed by the feature ------------------------------------------------------
    def show_demos(self, entries: list[DemoEntry]) -> None:
        for box in self._boxes.values():
            box.remove()
        self._boxes = {}
        self._ticked &= {e.id for e in entries}
        with self.picker:
            for e in sorted(entries, key=lambda e: e.id):
                box = self.gui.add_checkbox(checkbox_label(e), e.id in self._ticked)
                box.on_update(from_user(lambda ev, game_id=e.id: self._ticked_changed(game_id)))
                self._boxes[e.id] = box
        self.none.visible = not entries

    def show_sessions(self, rows: list[SessionRow]) -> None:
        """The practice sessions that can be watched here, newest first; the one picked stays picked."""
        labels = {session_label(r): r.id for r in sorted(rows, key=lambda r: r.id, reverse=True)}
        if labels == self._session_ids:
            return
        picked = self.session()
        self._session_ids = labels
        self.agent.options = (OBSERVATION, *labels)
        self.agent.value = next((label for label, sid in labels.items() if sid == picked), OBSERVATION)
        self._agent_changed()

    def show_running(self, running: bool) -> None:
        self.stop_button.disabled = not running
        self.watch_button.label = "Watch again" if running else "Watch"

    def show_status(self, text: str) -> None:
        self.status.content = text

    def show_message(self, text: str | None, error: bool = True) -> None:
        self.message.content = f"**{'Error' if error else 'Note'}:** {escape_markdown(text)}" if text else ""
        self.message.visible = bool(text)
