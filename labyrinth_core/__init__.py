"""labyrinth: learning from observation and practice using primitives, on a simulated marble maze.

The library, in layers that only import downward (docs/architecture.md): `sim` (mazes,
physics, the game), `demos` (game files, the database, the scripted teacher), `policies`,
`segmentation`, `learning`, `experiments`, `viz` (pictures) and `cli`. The names below are the
public API; the simulator's are imported at once, the rest when first used, so that
`import labyrinth_core` stays as light as the simulator.

    from labyrinth_core import load_maze, run_game, make_policy
    game = run_game(load_maze("brio-medium"), make_policy("random"), seed=0)
"""

from __future__ import annotations

import importlib
from importlib.metadata import PackageNotFoundError, version
from typing import Any

try:
    __version__ = version("labyrinth")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0+src"

from .errors import LabyrinthError
from .sim.game import Event, Game, GameResult, GameRules, Observation, Policy, run_game
from .sim.maze import DEFAULT_MAZE, Maze, builtin_maze_names, load_maze
from .sim.physics import BoardSim, BoardState, PhysicsConfig

# Imported on first use: name -> "module:attribute" (like Gymnasium's registry of entry points).
_LAZY = {
    "BatchedBoardSim": "labyrinth_core.sim.batched:BatchedBoardSim",
    "PathProgress": "labyrinth_core.sim.progress:PathProgress",
    "DemoStore": "labyrinth_core.demos.store:DemoStore",
    "GameFile": "labyrinth_core.demos.gamefile:GameFile",
    "load_game": "labyrinth_core.demos.gamefile:load_game",
    "save_game": "labyrinth_core.demos.gamefile:save_game",
    "Teacher": "labyrinth_core.demos.teacher:Teacher",
    "make_policy": "labyrinth_core.policies:make_policy",
    "segment_game": "labyrinth_core.segmentation:segment_game",
    "LearnerConfig": "labyrinth_core.learning.config:LearnerConfig",
    "PrimitiveAgent": "labyrinth_core.learning.agent:PrimitiveAgent",
    "agent_from_games": "labyrinth_core.learning.build:agent_from_games",
}


def __getattr__(name: str) -> Any:
    target = _LAZY.get(name)
    if target is None:
        raise AttributeError(f"module 'labyrinth_core' has no attribute {name!r}")
    module, _, attribute = target.partition(":")
    value = getattr(importlib.import_module(module), attribute)
    globals()[name] = value  # later look-ups skip this function
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


__all__ = [  # noqa: RUF022 (eager names, then the lazy ones in _LAZY order)
    "DEFAULT_MAZE",
    "BoardSim",
    "BoardState",
    "Event",
    "Game",
    "GameResult",
    "GameRules",
    "LabyrinthError",
    "Maze",
    "Observation",
    "PhysicsConfig",
    "Policy",
    "builtin_maze_names",
    "load_maze",
    "run_game",
    # the lazy names, written out so that tools can read __all__ without importing
    "BatchedBoardSim",
    "PathProgress",
    "DemoStore",
    "GameFile",
    "load_game",
    "save_game",
    "Teacher",
    "make_policy",
    "segment_game",
    "LearnerConfig",
    "PrimitiveAgent",
    "agent_from_games",
]
