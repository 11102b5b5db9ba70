"""A live agent game for the app: build an agent from chosen (or k random) demonstrations, then
step it frame by frame and read, after every step, what to draw: the ball and board, the current
primitive's name, its subgoal, and the stored experiences it drew on.

    run = AgentRun.start(maze, demo_ids=["teacher-0-003", "teacher-0-017"])   # or k=5, seed=...
    while not run.done:
        frame = run.step(2)          # 2 control steps per call: 2x real time at 60 calls per second
        draw(frame)                  # frame.primitive, frame.subgoal, frame.memory_points, ...

Stopping is dropping the object (nothing runs in the background); `restart(seed)` plays a new
game with the same agent.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..sim.game import Game, GameResult, GameRules
from ..sim.maze import Maze
from ..demos.store import DemoStore
from .agent import PrimitiveAgent
from .build import agent_from_games, database, pick_demos
from .config import LearnerConfig


@dataclass(frozen=True)
class AgentFrame:
    """What the scene shows after a step."""

    step: int
    clock: float  # s: play time plus penalties
    position: tuple[float, float]
    velocity: tuple[float, float]
    tilt: tuple[float, float]
    primitive: str  # e.g. "Roll To Corner"
    primitive_kind: str  # e.g. "roll_to_corner"
    subgoal: tuple[float, float]  # subgoal ball position (m)
    memory_points: tuple[tuple[float, float], ...]  # start positions of the experiences used
    memory_weights: tuple[float, ...]
    hole_falls: int
    resets: int
    done: bool
    completed: bool

    def to_dict(self) -> dict:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


class AgentRun:
    def __init__(self, maze: Maze, agent: PrimitiveAgent, demo_ids: Sequence[str], seed: int = 0,
                 rules: GameRules | None = None) -> None:
        self.maze = maze
        self.agent = agent
        self.demo_ids = list(demo_ids)
        self.rules = rules or GameRules()
        self.restart(seed)

    @classmethod
    def start(cls, maze: Maze, demo_ids: Sequence[str] | None = None, k: int | None = None, seed: int = 0,
              store: DemoStore | None = None, config: LearnerConfig | None = None) -> "AgentRun":
        """Learn from `demo_ids`, or from `k` demonstrations picked at random with `seed`."""
        store = store or DemoStore()
        if demo_ids is None:
            demo_ids = [e.id for e in pick_demos(database(store, maze), k or 5, np.random.default_rng(seed))]
        games = [store.load(i, maze) for i in demo_ids]
        return cls(maze, agent_from_games(maze, games, config), demo_ids, seed)

    def restart(self, seed: int = 0) -> AgentFrame:
        self.game = Game(self.maze, self.rules)
        self._obs = self.game.reset()
        self.agent.reset(seed)
        self._frame = self._snapshot()
        return self._frame

    @property
    def done(self) -> bool:
        return self.game.done

    @property
    def frame(self) -> AgentFrame:
        return self._frame

    def result(self) -> GameResult:
        return self.game.result()

    def step(self, n: int = 1) -> AgentFrame:
        """Up to n control steps (fewer if the game ends); the frame after them."""
        game, agent = self.game, self.agent
        for _ in range(n):
            if game.done:
                break
            cx, cy = agent.act(self._obs)
            game.step(cx, cy)
            self._obs = game.observation()
        self._frame = self._snapshot()
        return self._frame

    def _snapshot(self) -> AgentFrame:
        g = self.game
        st = g.sim.state
        recs = self.agent.log.records
        if recs:
            rec = recs[-1]
            kind, title = rec.kind.value, rec.kind.title
            subgoal = (float(rec.subgoal[0]), float(rec.subgoal[1]))
            pts = tuple((float(self.agent.memory.states[i, 0]), float(self.agent.memory.states[i, 1])) for i in rec.used)
            weights = tuple(float(w) for w in rec.weights)
        else:
            kind, title, subgoal, pts, weights = "", "", st.position, (), ()
        def pair(v) -> tuple[float, float]:  # noqa: ANN001
            return (float(v[0]), float(v[1]))

        return AgentFrame(g.steps, float(g.clock), pair(st.position), pair(st.velocity), pair(st.tilt), title, kind,
                          subgoal, pts, weights, g.hole_falls, g.resets, g.done, g.completed)
