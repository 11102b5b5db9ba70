"""Watching the agent that learned from observation play a maze, live, in a tab.

No viser here. `choose_demos` turns the Watch panel's choice (k at random with a seed, or the
ticked demonstrations) into demonstrations; `AgentBuilder` builds the agent from them with
`labyrinth_core.learning.build.agent_from_games` (and keeps the last one, so Watch again is
instant); `AgentRun` is the agent's game under the game protocol (`labyrinth_core.game.Game`),
paced by the wall clock at 1x, 2x or 4x. The tab's loop calls `catch_up(now)` and draws
`frame()`; Stop is just dropping the run.
"""

from __future__ import annotations

import logging
import threading
from dataclasses import dataclass
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from labyrinth_core.sim.game import Event, Game, GameResult
from labyrinth_core.learning.agent import PrimitiveAgent
from labyrinth_core.learning.build import LearningError, agent_from_games, pick_demos
from labyrinth_core.sim.maze import Maze
from labyrinth_core.segmentation.primitives import PrimitiveType
from labyrinth_core.demos.store import DemoEntry

from app.pacing import WallClockPacer
from app.recording import DemoLibrary
from app.session import Notice, describe_result, shared_progress

log = logging.getLogger(__name__)
WATCH_SPEEDS = (1.0, 2.0, 4.0)


class WatchChoice(BaseModel):
    """Which demonstrations the agent learns from, as picked in the Watch panel."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    mode: Literal["random", "chosen"] = "random"
    k: int = Field(5, ge=1, description="how many demonstrations at random")
    seed: int = Field(0, ge=0, description="seed of the random pick and of the agent's command noise")
    ids: tuple[str, ...] = ()


def choose_demos(entries: list[DemoEntry], choice: WatchChoice) -> list[DemoEntry]:
    """The demonstrations to learn from; LearningError says why there are none."""
    if not entries:
        raise LearningError("no demonstrations for this maze yet: play a game and save it first")
    if choice.mode == "chosen":
        if not choice.ids:
            raise LearningError("tick at least one demonstration to learn from (or pick 'k at random')")
        by_id = {e.id: e for e in entries}
        missing = [i for i in choice.ids if i not in by_id]
        if missing:
            raise LearningError(f"demonstration {missing[0]} is no longer in the database")
        return [by_id[i] for i in choice.ids]
    done = sorted((e for e in entries if e.meta.result.completed), key=lambda e: e.id)  # by id: the seed decides
    if not done:
        raise LearningError("none of this maze's demonstrations reached the goal: tick the ones to learn from")
    if choice.k > len(done):
        raise LearningError(
            f"asked for {choice.k} demonstrations at random but this maze has {len(done)} that reached the goal"
        )
    return pick_demos(done, choice.k, np.random.default_rng(choice.seed))


class AgentBuilder:
    """Builds agents for one tab; the last one is kept (by maze geometry and demonstration ids)."""

    def __init__(self, library: DemoLibrary) -> None:
        self.library = library
        self._lock = threading.Lock()
        self._last: tuple[tuple, PrimitiveAgent] | None = None
        self.builds = 0

    def build(self, maze: Maze, demos: list[DemoEntry]) -> PrimitiveAgent:
        key = (maze.geometry_hash(), tuple(e.id for e in demos))
        with self._lock:
            if self._last is not None and self._last[0] == key:
                return self._last[1]
        games = [self.library.load(e.id, maze) for e in demos]
        agent = agent_from_games(maze, games, name=f"agent:observe:{len(demos)}")
        with self._lock:
            self._last = (key, agent)
            self.builds += 1
        return agent


@dataclass(frozen=True)
class WatchFrame:
    """What to draw of the agent's game now."""

    position: tuple[float, float]
    tilt: tuple[float, float]
    clock: float
    play_time: float
    hole_falls: int
    resets: int
    steps: int
    done: bool
    primitive: int  # how many primitives the agent has begun (the current one's number); 0 before the first
    kind: PrimitiveType | None
    subgoal: tuple[float, float] | None
    used: np.ndarray  # (k, 2) start positions of the stored experiences the current subgoal came from
    used_subgoals: np.ndarray  # (k, 2) their subgoal positions
    weights: np.ndarray  # (k,) their kernel weights


class AgentRun:
    """One game of the agent, stepped on the wall clock at `speed` times real time."""

    def __init__(
        self, maze: Maze, agent: PrimitiveAgent, demo_ids: list[str], seed: int = 0, speed: float = 1.0
    ) -> None:
        self.lock = threading.RLock()
        self.maze = maze
        self.agent = agent
        self.demo_ids = list(demo_ids)
        self.seed = seed
        self.game = Game(maze, progress=shared_progress(maze))
        self.agent.reset(seed)
        self._pacer = WallClockPacer()
        self.set_speed(speed)
        self.error: str | None = None

    @property
    def done(self) -> bool:
        with self.lock:
            return self.game.done or self.error is not None

    def set_speed(self, speed: float, now: float | None = None) -> None:
        if not speed > 0:
            raise ValueError(f"watch speed must be positive, got {speed}")
        with self.lock:
            self.speed = float(speed)
            if now is not None and self._pacer.time is not None:
                self._pacer.anchor(now, self.game.steps)

    def catch_up(self, now: float) -> list[Notice]:
        """Step the agent's game until its play time matches the wall clock since the start times the speed."""
        with self.lock:
            if self.done:
                return []
            if self._pacer.time is None:  # the first frame starts the clock
                self._pacer.anchor(now, self.game.steps)
                return []
            return self.advance(self._pacer.due(now, self.game.steps, self.game.dt, self.speed))

    def advance(self, steps: int) -> list[Notice]:
        notices: list[Notice] = []
        with self.lock:
            game = self.game
            for _ in range(max(0, steps)):
                if self.done:
                    break
                try:
                    events = game.step(*self.agent.act(game.observation()))
                except Exception as exc:  # a failing agent ends its game with a message, not the tab's loop
                    log.exception("the agent failed")
                    self.error = f"the agent stopped at {game.clock:.1f} s: {type(exc).__name__}: {exc}"
                    notices.append(Notice("failed", game.clock, self.error))
                    break
                pen = game.rules.penalty_seconds
                where = game.recording.position[-1]  # where it failed: the ball has been moved on since
                if events & Event.HOLE:
                    notices.append(Notice("hole", game.clock, f"The agent fell into a hole: +{pen:g} s", where))
                if events & Event.RESET:
                    quiet = game.rules.no_progress_seconds
                    text = f"No progress for {quiet:g} s: moved on, +{pen:g} s"
                    notices.append(Notice("reset", game.clock, text, where))
                if game.done:
                    res = game.result()
                    kind = "goal" if res.completed else "gave_up"
                    notices.append(Notice(kind, game.clock, f"The agent {describe_result(res)}."))
        return notices

    def result(self) -> GameResult | None:
        with self.lock:
            return self.game.result() if self.game.done else None

    def frame(self) -> WatchFrame:
        with self.lock:
            g = self.game
            st = g.sim.state
            recs = self.agent.log.records
            empty = np.zeros((0, 2))
            if not recs:
                return WatchFrame(st.position, st.tilt, g.clock, g.play_time, g.hole_falls, g.resets, g.steps,
                                  self.done, 0, None, None, empty, empty, np.zeros(0))
            rec = recs[-1]
            mem = self.agent.memory
            used = np.asarray(rec.used, dtype=np.int64)
            return WatchFrame(
                st.position, st.tilt, g.clock, g.play_time, g.hole_falls, g.resets, g.steps, self.done,
                len(recs), rec.kind, (float(rec.subgoal[0]), float(rec.subgoal[1])),
                mem.states[used, :2].copy(), mem.subgoals[used, :2].copy(), np.asarray(rec.weights, float).copy(),
            )

    def memory_positions(self) -> np.ndarray:
        """(M, 2) where every stored experience starts."""
        return self.agent.memory.states[:, :2].copy()


def watch_text(run: AgentRun, fr: WatchFrame) -> str:
    """The Watch panel's status: the current primitive (or how the game ended), the clock with its
    penalties, and what the agent learned from."""
    pen = run.game.rules.penalty_seconds
    if run.error is not None:
        head = f"**Stopped:** {run.error}"
    elif fr.done:
        res = run.result()
        head = f"**{'Goal!' if res.completed else 'Time is up.'}** The agent {describe_result(res)}." if res else ""
    elif fr.kind is None or fr.subgoal is None:
        head = "**Starting…**"
    else:
        x, y = fr.subgoal
        head = (f"### {fr.kind.title}\n\nprimitive #{fr.primitive}, subgoal at ({x * 100:.1f}, {y * 100:.1f}) cm "
                f"from {len(fr.used)} stored experience{'s' * (len(fr.used) != 1)}")
    ids = run.demo_ids
    shown = ", ".join(ids[:4]) + (f" and {len(ids) - 4} more" if len(ids) > 4 else "")
    return (
        f"{head}\n\n**{fr.clock:.1f} s** (play {fr.play_time:.1f} s + {fr.hole_falls + fr.resets} × {pen:g} s) · "
        f"{fr.hole_falls} falls · {fr.resets} resets · {run.speed:g}×\n\n"
        f"learned from {len(ids)} demonstration{'s' * (len(ids) != 1)} ({shown}): "
        f"{len(run.agent.memory)} experiences in memory"
    )
