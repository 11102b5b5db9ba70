"""Building an agent from observed games: segment each game into primitive instances, store them
in memory, learn the action generator. Only what an observer sees goes in: the games' arrays
and the maze (never the teacher's intent labels in the metadata)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..demos.gamefile import GameFile
from ..demos.store import DemoEntry, DemoStore, Listing
from ..errors import LabyrinthError
from ..segmentation import segment_game
from ..segmentation.primitives import PrimitiveInstance
from ..segmentation.recognizers import SegmenterConfig
from ..sim.maze import Maze
from ..sim.physics import PhysicsConfig
from ..sim.progress import PathProgress
from .agent import PrimitiveAgent
from .config import LearnerConfig
from .pieces import continuations, straight_pieces


class LearningError(LabyrinthError):
    """Demonstrations that cannot make an agent (none, too few, of another maze)."""


def observed_instances(
    games: Sequence[GameFile], maze: Maze, segmenter: SegmenterConfig | None = None
) -> list[PrimitiveInstance]:
    """Every primitive instance the segmenter finds in the games, except those that ended in a
    hole fall or a reset (their subgoal is where the player failed: nothing to imitate)."""
    out: list[PrimitiveInstance] = []
    for game in games:
        found = segment_game(game, maze, segmenter, game_id=getattr(game, "id", "")).instances
        out.extend(p for p in found if not p.extra.get("failed"))
    return out


def agent_from_instances(
    maze: Maze,
    instances: Sequence[PrimitiveInstance],
    config: LearnerConfig | None = None,
    name: str = "agent",
    progress: PathProgress | None = None,
    physics: PhysicsConfig | None = None,
) -> PrimitiveAgent:
    """`physics`: the game's (the agent's time step and tilt limits are the board's)."""
    if not instances:
        raise LearningError("the demonstrations contain no recognisable primitive: nothing to learn from")
    config = config or LearnerConfig()
    pc = config.pieces
    pieces = straight_pieces(instances, pc.tolerance, pc.min_steps) if pc.split else list(instances)
    stored = pieces + continuations(pieces, pc.continuation_every) if pc.continuation_every else pieces
    return PrimitiveAgent.from_instances(
        maze, pieces, config, name=name, memory_instances=stored, progress=progress, physics=physics
    )


def agent_from_games(
    maze: Maze,
    games: Sequence[GameFile],
    config: LearnerConfig | None = None,
    name: str = "agent",
    physics: PhysicsConfig | None = None,
) -> PrimitiveAgent:
    if not games:
        raise LearningError("no demonstrations to learn from")
    segmenter = config.segmenter if config is not None else None
    return agent_from_instances(maze, observed_instances(games, maze, segmenter), config, name, physics=physics)


def pick_demos(entries: Sequence[DemoEntry], k: int, rng: np.random.Generator) -> list[DemoEntry]:
    """k different demonstrations at random."""
    if k < 1:
        raise LearningError(f"the number of demonstrations must be at least 1, got {k}")
    if k > len(entries):
        raise LearningError(f"asked for {k} demonstrations but the database has only {len(entries)}")
    idx = rng.choice(len(entries), size=k, replace=False)
    return [entries[int(i)] for i in sorted(idx)]


def database_listing(store: DemoStore, maze: Maze, player: str | None = None, failed_games: bool = True) -> Listing:
    """The maze's completed demonstrations (optionally one player's, or a prefix like 'teacher:';
    without `failed_games`, only those with no hole fall or reset), and the unreadable files skipped
    on the way (for the caller to report)."""
    found, skipped = store.scan(maze.name, player=player)
    entries = [e for e in found if e.meta.result.completed and e.meta.maze_hash == maze.geometry_hash()]
    if not failed_games:
        entries = [e for e in entries if e.meta.result.penalties == 0]
    if not entries:
        who = f" by {player!r}" if player else ""
        what = "completed" if failed_games else "failure-free completed"
        raise LearningError(f"no {what} demonstrations{who} for maze {maze.name!r} in {store.root}")
    return Listing(entries, skipped)


def database(store: DemoStore, maze: Maze, player: str | None = None, failed_games: bool = True) -> list[DemoEntry]:
    """The entries of `database_listing`, for callers that do not report skipped files."""
    return database_listing(store, maze, player, failed_games).entries
