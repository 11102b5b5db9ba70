"""labyrinth: learning from observation and practice using primitives, on a simulated marble maze.

The core library: mazes, pymunk physics, the game protocol, demonstrations, segmentation,
learners and experiments. `labyrinth --help` lists the command-line tools.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("labyrinth")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0+src"

from .sim.game import Event, Game, GameResult, GameRules, Observation, Policy, run_game  # noqa: E402
from .sim.maze import DEFAULT_MAZE, Maze, builtin_maze_names, load_maze  # noqa: E402
from .sim.physics import BoardSim, BoardState, PhysicsConfig  # noqa: E402

__all__ = [
    "DEFAULT_MAZE",
    "BoardSim",
    "BoardState",
    "Event",
    "Game",
    "GameResult",
    "GameRules",
    "Maze",
    "Observation",
    "PhysicsConfig",
    "Policy",
    "builtin_maze_names",
    "load_maze",
    "run_game",
]
