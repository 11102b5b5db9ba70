"""Practised agents for Watch: which practice sessions a tab can watch, and a session's player at
its newest checkpoint, learning frozen.

No viser here. A primitive session's player is a `PrimitiveAgent` (its game is the core's
`AgentRun`, marks and all); a direct session's is a greedy Q-table policy, played by `PolicyRun`,
which shows no primitives. A session practised on another board is refused with a message: the
agent learned that board's walls and holes, not this one's.
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import numpy as np

from app.presets import preset_note
from labyrinth_core.errors import LabyrinthError
from labyrinth_core.learning.agent import PrimitiveAgent
from labyrinth_core.learning.build import LearningError
from labyrinth_core.learning.live import AgentFrame, AgentRun
from labyrinth_core.learning.registry import PLAYABLE, REGISTRY
from labyrinth_core.sessions.runner import practised_agent
from labyrinth_core.sessions.store import SessionRow, SessionStore
from labyrinth_core.sim.game import Policy
from labyrinth_core.sim.maze import Maze, load_maze

OBSERVATION = REGISTRY[PLAYABLE["agent"]].label  # "learned from observation"


def learner_text(row: SessionRow) -> str:
    """'primitives (tables)', 'primitives (tables) · paper preset' or 'direct': what practised, in a few words."""
    c = row.config
    return f"{c.learner} ({c.q}){preset_note(c.preset)}" if c.is_primitive else c.learner


def session_label(row: SessionRow) -> str:
    """The session as the Watch panel's menu lists it."""
    return f"session {row.id} · {learner_text(row)} · {row.state}"


@functools.lru_cache(maxsize=64)
def maze_geometry(spec: str) -> str | None:
    """The geometry hash of a session's maze (a built-in name or a file), None if it does not load.
    Kept: the sessions are listed again at every change (a maze file edited since is still checked
    for real when its session is watched)."""
    try:
        return load_maze(spec).geometry_hash()
    except (LabyrinthError, OSError):
        return None


def sessions_on(rows: list[SessionRow], maze_label: str, maze: Maze) -> list[SessionRow]:
    """The sessions practised on the tab's maze: named as the tab names it, or by the maze's own
    name, or (a maze file, stored by its absolute path) one with the same walls and holes."""
    here = maze.geometry_hash()
    return [r for r in rows if r.config.maze in (maze_label, maze.name) or maze_geometry(r.config.maze) == here]


class Practised(NamedTuple):
    row: SessionRow
    games: int  # practice games behind the checkpoint it was loaded from (0: none yet, as it started)
    player: PrimitiveAgent | Policy

    @property
    def is_primitive(self) -> bool:
        return isinstance(self.player, PrimitiveAgent)


def load_practised(store: SessionStore, sid: int, maze: Maze) -> Practised:
    """Session `sid`'s player at its newest checkpoint, to play `maze`; LabyrinthError says why not."""
    row = store.get(sid)
    if load_maze(row.config.maze).geometry_hash() != maze.geometry_hash():
        raise LearningError(
            f"session {sid} practised on the maze {row.config.maze}, not this one: pick that maze in Play to watch it"
        )
    player = practised_agent(store, sid)
    checkpoint = store.checkpoint(sid)  # read after the player: a newer checkpoint only makes this an undercount
    return Practised(row, 0 if checkpoint is None else checkpoint.games, player)


def _pair(v: np.ndarray) -> tuple[float, float]:
    return (float(v[0]), float(v[1]))


class PolicyRun(AgentRun):
    """The game of a player that is not a primitive agent (a direct session's greedy Q table), with
    the same stepping and notices as an agent's: no primitives, no subgoal, no memory."""

    def frame(self) -> AgentFrame:
        g = self.game
        st = g.sim.state
        return AgentFrame(
            g.steps,
            float(g.clock),
            float(g.play_time),
            _pair(st.position),
            _pair(st.velocity),
            _pair(st.tilt),
            0,
            None,
            None,
            (),
            (),
            (),
            g.hole_falls,
            g.resets,
            self.done,
            g.completed,
        )

    def memory_positions(self) -> np.ndarray:
        return np.zeros((0, 2))
