"""Watching an agent play a maze, live, in a tab: the one that learned from observation, or a
practice session's player.

No viser here. `choose_demos` turns the Watch panel's choice (k at random with a seed, or the
ticked demonstrations) into demonstrations; `AgentBuilder` builds the agent from them with
`labyrinth_core.learning.build.agent_from_games` (and keeps the last one, so Watch again is
instant); `WatchRun` paces the core's `AgentRun` (the agent's game under the game protocol), or
a practised player's game (`app.watch.practised`), by the wall clock at 1x, 2x or 4x. The tab's
loop calls `catch_up(now)` and draws `frame()`; Stop is just dropping the run.
"""

from __future__ import annotations

import threading
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from app.gui import speed_label
from app.mazes import shared_progress
from app.pacing import WallClockPacer
from app.presets import preset_note
from app.recording import DemoLibrary
from app.text import escape_markdown
from app.watch.practised import PolicyRun, Practised, learner_text
from labyrinth_core.demos.store import DemoEntry
from labyrinth_core.learning.agent import PrimitiveAgent
from labyrinth_core.learning.build import LearningError, agent_from_games, pick_demos
from labyrinth_core.learning.config import LearnerConfig
from labyrinth_core.learning.live import AgentFrame, AgentRun
from labyrinth_core.learning.presets import DEFAULT_PRESET, PresetName, preset
from labyrinth_core.sim.game import GameResult
from labyrinth_core.sim.maze import Maze
from labyrinth_core.sim.notices import Notice, describe_result

WATCH_SPEEDS = (1.0, 2.0, 4.0)


class WatchChoice(BaseModel):
    """Which demonstrations the agent learns from, as picked in the Watch panel."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    mode: Literal["random", "chosen"] = "random"
    k: int = Field(5, ge=1, description="how many demonstrations at random")
    seed: int = Field(0, ge=0, description="seed of the random pick and of the agent's command noise")
    ids: tuple[str, ...] = ()
    preset: PresetName = Field(DEFAULT_PRESET, description="the learner settings preset (learning.presets)")

    @property
    def learner(self) -> LearnerConfig:
        """The observation learner's settings: the preset's."""
        return preset(self.preset).learner


def choose_demos(entries: list[DemoEntry], choice: WatchChoice) -> list[DemoEntry]:
    """The demonstrations to learn from; LearningError says why there are none. A preset whose database
    holds no game with a failure (the paper's) neither picks nor takes one."""
    if not entries:
        raise LearningError("no demonstrations for this maze yet: play a game and save it first")
    clean_only = not choice.learner.learn_from_failed_games
    if choice.mode == "chosen":
        if not choice.ids:
            raise LearningError("tick at least one demonstration to learn from (or pick 'k at random')")
        by_id = {e.id: e for e in entries}
        missing = [i for i in choice.ids if i not in by_id]
        if missing:
            raise LearningError(f"demonstration {missing[0]} is no longer in the database")
        failed = [i for i in choice.ids if clean_only and by_id[i].meta.result.penalties > 0]
        if failed:
            raise LearningError(
                f"demonstration {failed[0]} has falls or resets: the {choice.preset} preset learns only from "
                "games without any (untick it, or pick the default preset)"
            )
        return [by_id[i] for i in choice.ids]
    done = sorted((e for e in entries if e.meta.result.completed), key=lambda e: e.id)  # by id: the seed decides
    if not done:
        raise LearningError("none of this maze's demonstrations reached the goal: tick the ones to learn from")
    what = "that reached the goal"
    if clean_only:
        done = [e for e in done if e.meta.result.penalties == 0]
        what = f"that reached the goal without a fall or reset (all the {choice.preset} preset learns from)"
    if choice.k > len(done):
        raise LearningError(f"asked for {choice.k} demonstrations at random but this maze has {len(done)} {what}")
    return pick_demos(done, choice.k, np.random.default_rng(choice.seed))


class AgentBuilder:
    """Builds agents for one tab; the last one is kept (by maze geometry, demonstration ids and settings)."""

    def __init__(self, library: DemoLibrary) -> None:
        self.library = library
        self._lock = threading.Lock()
        self._last: tuple[tuple, PrimitiveAgent] | None = None
        self.builds = 0

    def build(self, maze: Maze, demos: list[DemoEntry], config: LearnerConfig | None = None) -> PrimitiveAgent:
        """The agent that learned from `demos` with `config` (None: LearnerConfig's defaults)."""
        config = LearnerConfig() if config is None else config
        key = (maze.geometry_hash(), tuple(e.id for e in demos), config.model_dump_json())
        with self._lock:
            if self._last is not None and self._last[0] == key:
                return self._last[1]
        games = [self.library.load(e.id, maze) for e in demos]
        agent = agent_from_games(maze, games, config, name=f"agent:observe:{len(demos)}")
        with self._lock:
            self._last = (key, agent)
            self.builds += 1
        return agent


class WatchRun:
    """The agent's game (`labyrinth_core.learning.live.AgentRun`) stepped on the wall clock at
    `speed` times real time; the tab's loop and the GUI's threads may call it at once."""

    def __init__(
        self,
        agent_run: AgentRun,
        speed: float = 1.0,
        practised: Practised | None = None,
        preset: PresetName = DEFAULT_PRESET,
    ) -> None:
        self.agent_run = agent_run
        self.practised = practised  # the practice session it comes from; None: learned from observation only
        self.preset = preset  # the settings it learned from observation with (a practised one: its session's)
        self.lock = threading.RLock()
        self._pacer = WallClockPacer()
        self.set_speed(speed)

    @classmethod
    def play(
        cls,
        maze: Maze,
        agent: PrimitiveAgent,
        demo_ids: list[str],
        seed: int = 0,
        speed: float = 1.0,
        preset: PresetName = DEFAULT_PRESET,
    ) -> WatchRun:
        """A fresh game of `agent` (built with `preset`'s settings) on `maze` (with the path-progress table
        every tab shares)."""
        return cls(AgentRun(maze, agent, demo_ids, seed, progress=shared_progress(maze)), speed, preset=preset)

    @classmethod
    def play_practised(cls, maze: Maze, practised: Practised, seed: int = 0, speed: float = 1.0) -> WatchRun:
        """A fresh game of a practice session's player on `maze`."""
        run_type = AgentRun if practised.is_primitive else PolicyRun
        run = run_type(maze, practised.player, practised.row.demo_ids, seed, progress=shared_progress(maze))
        return cls(run, speed, practised)

    @property
    def done(self) -> bool:
        with self.lock:
            return self.agent_run.done

    def set_speed(self, speed: float, now: float | None = None) -> None:
        if not speed > 0:
            raise ValueError(f"watch speed must be positive, got {speed}")
        with self.lock:
            self.speed = float(speed)
            if now is not None and self._pacer.time is not None:
                self._pacer.anchor(now, self.agent_run.game.steps)

    def catch_up(self, now: float) -> list[Notice]:
        """Step the agent's game until its play time matches the wall clock since the start times the speed."""
        with self.lock:
            run = self.agent_run
            if run.done:
                return []
            if self._pacer.time is None:  # the first frame starts the clock
                self._pacer.anchor(now, run.game.steps)
                return []
            return run.advance(self._pacer.due(now, run.game.steps, run.game.dt, self.speed))

    def advance(self, steps: int) -> list[Notice]:
        with self.lock:
            return self.agent_run.advance(steps)

    def frame(self) -> AgentFrame:
        with self.lock:
            return self.agent_run.frame()

    def result(self) -> GameResult | None:
        with self.lock:
            return self.agent_run.result()


def watch_text(watched: WatchRun, fr: AgentFrame) -> str:
    """The Watch panel's status: the current primitive (or how the game ended), the clock with its
    penalties, and what the agent learned from."""
    run = watched.agent_run
    pen = run.game.rules.penalty_seconds
    if run.error is not None:
        head = f"**Stopped:** {escape_markdown(run.error)}"
    elif fr.done:
        res = run.result()
        head = f"**{'Goal!' if res.completed else 'Time is up.'}** The agent {describe_result(res)}." if res else ""
    elif watched.practised is not None and not watched.practised.is_primitive:
        head = "**Playing greedily**: the practised Q table's best tilt step in the ball's cell (no primitives)"
    elif fr.kind is None or fr.subgoal is None:
        head = "**Starting…**"
    else:
        x, y = fr.subgoal
        head = (
            f"### {fr.kind.title}\n\nprimitive #{fr.primitive}, subgoal at ({x * 100:.1f}, {y * 100:.1f}) cm "
            f"from {len(fr.memory_points)} stored experience{'s' * (len(fr.memory_points) != 1)}"
        )
    ids = run.demo_ids
    shown = ", ".join(escape_markdown(i) for i in ids[:4]) + (f" and {len(ids) - 4} more" if len(ids) > 4 else "")
    learned = f"{len(ids)} demonstration{'s' * (len(ids) != 1)} ({shown})"
    p = watched.practised
    if p is None:
        source = f"learned from {learned}{preset_note(watched.preset)}: {len(run.agent.memory)} experiences in memory"
    else:
        at = (
            f"{p.games} practice game{'s' * (p.games != 1)} at its newest checkpoint"
            if p.games
            else "no checkpoint yet, so the player as practice starts"
        )
        source = f"practised in session {p.row.id}, {escape_markdown(learner_text(p.row))}: {at}"
        if p.is_primitive:
            source += f"; observed {learned}: {len(run.agent.memory)} experiences in memory"
    return (
        f"{head}\n\n**{fr.clock:.1f} s** (play {fr.play_time:.1f} s + {fr.hole_falls + fr.resets} × {pen:g} s) · "
        f"{fr.hole_falls} falls · {fr.resets} resets · {speed_label(watched.speed)}\n\n{source}"
    )
