"""A live agent game: build an agent from chosen (or k random) demonstrations, then step it and
read, after every step, what to draw: the ball and board, the current primitive, its subgoal,
and the stored experiences it drew on.

    run = AgentRun.start(maze, demo_ids=["teacher-0-003", "teacher-0-017"])   # or k=5, seed=...
    while not run.done:
        frame = run.step(2)          # 2 control steps per call: 2x real time at 60 calls per second
        draw(frame)                  # frame.kind, frame.subgoal, frame.memory_points, ...

No clock here: the caller decides how many steps a call makes (the app paces them on the wall
clock). `advance(n)` returns the game's notices (penalties, the goal, the end of time); an agent
that raises ends its game with a "failed" notice instead of raising. Stopping is dropping the
object (nothing runs in the background); `restart(seed)` plays a new game with the same agent.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np

from ..demos.store import DemoStore
from ..segmentation.primitives import PrimitiveType
from ..sim.game import Game, GameResult, GameRules
from ..sim.maze import Maze
from ..sim.notices import AGENT, Notice, game_notices
from ..sim.progress import PathProgress
from .agent import PrimitiveAgent
from .build import agent_from_games, database, pick_demos
from .config import LearnerConfig

log = logging.getLogger(__name__)
Point = tuple[float, float]


@dataclass(frozen=True)
class AgentFrame:
    """What the scene shows after a step (plain data: `to_dict()` is JSON)."""

    step: int
    clock: float  # s: play time plus penalties
    play_time: float
    position: Point
    velocity: Point
    tilt: Point
    primitive: int  # how many primitives the agent has begun (the current one's number); 0 before the first
    kind: PrimitiveType | None  # the current primitive's type
    subgoal: Point | None  # its subgoal ball position (m)
    memory_points: tuple[Point, ...]  # start positions of the stored experiences the subgoal came from
    memory_subgoals: tuple[Point, ...]  # their own subgoal positions
    memory_weights: tuple[float, ...]  # their kernel weights
    hole_falls: int
    resets: int
    done: bool
    completed: bool

    def to_dict(self) -> dict:
        return asdict(self)


def _pair(v: Sequence[float]) -> Point:
    return (float(v[0]), float(v[1]))


class AgentRun:
    """One game of the agent, stepped by the caller."""

    def __init__(
        self,
        maze: Maze,
        agent: PrimitiveAgent,
        demo_ids: Sequence[str],
        seed: int = 0,
        rules: GameRules | None = None,
        progress: PathProgress | None = None,
    ) -> None:
        """`progress`: the maze's path-progress table, if the caller shares one between games."""
        self.maze = maze
        self.agent = agent
        self.demo_ids = list(demo_ids)
        self.rules = rules or GameRules()
        self._progress = progress
        self.restart(seed)

    @classmethod
    def start(
        cls,
        maze: Maze,
        demo_ids: Sequence[str] | None = None,
        k: int | None = None,
        seed: int = 0,
        store: DemoStore | None = None,
        config: LearnerConfig | None = None,
    ) -> AgentRun:
        """Learn from `demo_ids`, or from `k` demonstrations picked at random with `seed`."""
        store = store or DemoStore()
        if demo_ids is None:
            demo_ids = [e.id for e in pick_demos(database(store, maze), k or 5, np.random.default_rng(seed))]
        games = [store.load(i, maze) for i in demo_ids]
        return cls(maze, agent_from_games(maze, games, config), demo_ids, seed)

    def restart(self, seed: int = 0) -> AgentFrame:
        self.seed = seed
        self.game = Game(self.maze, self.rules, progress=self._progress)
        self.agent.reset(seed)
        self.error: str | None = None  # why the agent stopped, if it raised
        return self.frame()

    @property
    def done(self) -> bool:
        return self.game.done or self.error is not None

    def result(self) -> GameResult | None:
        return self.game.result() if self.game.done else None

    def advance(self, steps: int) -> list[Notice]:
        """Up to `steps` control steps (fewer if the game ends); what to tell about them."""
        notices: list[Notice] = []
        game = self.game
        for _ in range(max(0, steps)):
            if self.done:
                break
            try:
                events = game.step(*self.agent.act(game.observation()))
            except Exception as exc:  # a failing agent ends its game with a message, not its caller's loop
                log.exception("the agent failed")
                self.error = f"the agent stopped at {game.clock:.1f} s: {type(exc).__name__}: {exc}"
                notices.append(Notice("failed", game.clock, self.error))
                break
            notices += game_notices(game, events, AGENT)
        return notices

    def step(self, n: int = 1) -> AgentFrame:
        """Up to n control steps; the frame after them."""
        self.advance(n)
        return self.frame()

    def frame(self) -> AgentFrame:
        g = self.game
        st = g.sim.state
        recs = self.agent.log.records
        kind, subgoal, points, subgoals, weights = None, None, (), (), ()
        if recs:
            rec = recs[-1]
            mem = self.agent.memory
            kind, subgoal = rec.kind, _pair(rec.subgoal)
            points = tuple(_pair(mem.states[i]) for i in rec.used)
            subgoals = tuple(_pair(mem.subgoals[i]) for i in rec.used)
            weights = tuple(float(w) for w in rec.weights)
        return AgentFrame(
            g.steps,
            float(g.clock),
            float(g.play_time),
            _pair(st.position),
            _pair(st.velocity),
            _pair(st.tilt),
            len(recs),
            kind,
            subgoal,
            points,
            subgoals,
            weights,
            g.hole_falls,
            g.resets,
            self.done,
            g.completed,
        )

    def memory_positions(self) -> np.ndarray:
        """(M, 2) where every stored experience starts."""
        return self.agent.memory.states[:, :2].copy()
