"""Fixtures shared by the tests of every room (shared constants and mazes: tests/helpers.py)."""

from __future__ import annotations

import pytest

from labyrinth_core.demos.gamefile import GameFile
from labyrinth_core.demos.store import DemoStore
from labyrinth_core.policies import RandomPolicy
from labyrinth_core.sim.game import Game, GameRules, run_game
from labyrinth_core.sim.maze import Maze
from tests.helpers import MEDIUM


@pytest.fixture(scope="session")
def maze() -> Maze:
    """brio-medium, the default maze."""
    return MEDIUM


@pytest.fixture(scope="session")
def falls_game(maze: Maze) -> Game:
    """A short random game on brio-medium with hole falls (and not completed). Do not step it."""
    game = run_game(maze, RandomPolicy(0.02), seed=1, rules=GameRules(max_game_seconds=25))
    assert game.hole_falls > 0
    return game


@pytest.fixture(scope="session")
def shipped_demos(maze: Maze) -> list[GameFile]:
    """The first five games of the shipped demonstration database (demos/brio-medium)."""
    store = DemoStore()
    entries = store.list(maze.name)
    assert len(entries) >= 5, "the shipped database demos/brio-medium is missing"
    return [store.load(e.id, maze) for e in entries[:5]]
