"""Watch: an agent plays the tab's maze on its board: the one that learned from observation, or a
practice session's player at its newest checkpoint.

Watch builds the agent (segmenting the chosen demonstrations) or loads the session's player in
the GUI's thread, then hands the board to its game, which the tab's own loop steps and draws: a
tab that closes stops its agent with it. `_generation` counts Watch and Stop presses, so an agent
whose building finishes after a Stop (or another Watch) is dropped. The sessions offered are the
server's (`tab.sessions`) on this tab's maze, listed again whenever the hub says they changed.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

from app.host import GuiClock, TabHost
from app.notices import AGENT_TITLES, tell
from app.text import escape_markdown
from app.watch.marks import AgentMarks
from app.watch.panel import WatchPanel
from app.watch.practised import load_practised, sessions_on
from app.watch.run import AgentBuilder, WatchChoice, WatchRun, choose_demos, watch_text
from labyrinth_core.demos.store import DemoEntry
from labyrinth_core.errors import LabyrinthError
from labyrinth_core.learning.presets import DEFAULT_PRESET
from labyrinth_core.sim.maze import Maze

PATH_COVER = "agent"


class WatchFeature:
    def __init__(self, tab: TabHost) -> None:
        self.tab = tab
        self.lock = threading.RLock()
        self.builder = AgentBuilder(tab.library)
        self.run: WatchRun | None = None
        self.marks: AgentMarks | None = None
        self._generation = 0
        self._done_shown = False
        self.panel = WatchPanel(tab.client.gui, self)
        self.refresh_sessions()
        self._unsubscribe = tab.sessions.subscribe(lambda changed: self.refresh_sessions())

    @property
    def active(self) -> bool:
        return self.run is not None

    def release(self) -> None:
        """Another feature takes the board: the agent's game ends."""
        self._end()

    def forget(self) -> None:
        """Stop, or the maze changes: end the game, and drop an agent still being built."""
        with self.lock:
            self._generation += 1
            self._end()

    def close(self) -> None:
        """The page is gone: drop the agent's game (and one still being built) without drawing anything."""
        self._unsubscribe()
        with self.lock:
            self._generation += 1
            self.run = None
            self.marks = None

    def show_demos(self, entries: list[DemoEntry]) -> None:
        self.panel.show_demos(entries)
        self.refresh_sessions()  # the maze may have changed

    def refresh_sessions(self) -> None:
        """Offer the server's practice sessions on this tab's maze."""
        tab = self.tab
        self.panel.show_sessions(sessions_on(tab.sessions.rows(), tab.maze_label, tab.maze))

    def frame(self, now: float, gui: GuiClock) -> bool:
        """Step and draw the agent's game; False if there is none (the board is free)."""
        with self.lock:
            run = self.run
            if run is None:
                return False
            for notice in run.catch_up(now):
                tell(self.tab.client, self.tab.view, notice, AGENT_TITLES)
            fr = run.frame()
            self.tab.view.show(fr.tilt, fr.position)
            if self.marks is not None and self.marks.show(fr):
                self.tab.client.flush()
            if gui.due(now, force=fr.done and not self._done_shown):
                self._done_shown = fr.done
                self.panel.show_status(watch_text(run, fr))
            return True

    # --- from the panel -------------------------------------------------------------------
    def watch(self, choice: WatchChoice) -> None:
        tab, panel = self.tab, self.panel
        maze = tab.maze
        try:
            demos = choose_demos(tab.library.entries(maze), choice)
        except LabyrinthError as exc:
            panel.show_message(str(exc))
            return
        generation = self._begin()
        n = len(demos)
        ids = ", ".join(escape_markdown(e.id) for e in demos)
        with_preset = "" if choice.preset == DEFAULT_PRESET else f" with the {choice.preset} preset"
        panel.show_status(f"**Learning** from {n} demonstration{'s' * (n != 1)}{with_preset}: {ids} …")
        self._load_and_play(
            generation,
            maze,
            lambda: WatchRun.play(
                maze,
                self.builder.build(maze, demos, choice.learner),  # segments the games and fits the action generator
                [e.id for e in demos],
                seed=choice.seed,
                speed=panel.speed_value(),
                preset=choice.preset,
            ),
        )

    def watch_session(self, sid: int, seed: int) -> None:
        """Watch practice session `sid`'s player, at its newest checkpoint, play this maze."""
        tab, panel = self.tab, self.panel
        maze = tab.maze
        generation = self._begin()
        panel.show_status(f"**Loading** session {sid}'s player at its newest checkpoint …")
        self._load_and_play(
            generation,
            maze,
            lambda: WatchRun.play_practised(
                maze, load_practised(tab.sessions.store(), sid, maze), seed=seed, speed=panel.speed_value()
            ),
        )

    def _load_and_play(self, generation: int, maze: Maze, load: Callable[[], WatchRun]) -> None:
        """Build the agent's game (slow, in the GUI's thread) and play it, unless Stop, another Watch, a
        closed tab or another maze came first; a LabyrinthError is told in the panel."""
        try:
            run = load()
        except LabyrinthError as exc:
            with self.lock:
                if generation == self._generation:
                    self.panel.show_status("")
                    self.panel.show_message(str(exc))
            return
        with self.lock:
            if not self._stale(generation, maze):
                self._start(run)

    def _begin(self) -> int:
        """Take the board for a new agent's game; the generation that game belongs to."""
        self.tab.take_board(self)
        with self.lock:
            self._generation += 1
            generation = self._generation
            self._end()
        self.panel.show_message(None)
        return generation

    def _stale(self, generation: int, maze: Maze) -> bool:
        tab = self.tab
        return generation != self._generation or tab.closed or maze is not tab.maze or tab.view.board is None

    def _start(self, run: WatchRun) -> None:
        """The board shows `run`'s game from now on, with the agent's marks if it has primitives."""
        tab = self.tab
        tab.view.clear_marks()
        if run.practised is None or run.practised.is_primitive:
            self.marks = AgentMarks(tab.client, tab.view.board, run.agent_run.memory_positions())
            tab.view.cover_path(PATH_COVER, True)
        self._done_shown = False
        self.run = run
        self.panel.show_running(True)

    def stop(self) -> None:
        with self.lock:
            stopped = self.run is not None
            self.forget()
        self.panel.show_status("Stopped: the board is yours again." if stopped else "")

    def set_speed(self, speed: float) -> None:
        with self.lock:
            if self.run is not None:
                self.run.set_speed(speed, time.perf_counter())

    def _end(self) -> None:
        with self.lock:
            if self.run is None and self.marks is None:
                return
            self.run = None
            if self.marks is not None:
                self.marks.remove()
                self.marks = None
                self.tab.view.cover_path(PATH_COVER, False)
            self.tab.view.clear_marks()
            self.panel.show_running(False)
