"""Shared fixtures of the hostile-input suite: one short real game, its arrays and metadata."""

from __future__ import annotations

import json

import numpy as np
import pytest

from labyrinth_core import GameRules, run_game
from labyrinth_core.demos.gamefile import GameMeta
from labyrinth_core.policies import RandomPolicy

CREATED = "2025-01-31T12:00:00+00:00"


@pytest.fixture(scope="session")
def game(maze):
    """A short random game on brio-medium (gives up after 4 s of clock)."""
    return run_game(maze, RandomPolicy(0.02), seed=3, rules=GameRules(max_game_seconds=4))


@pytest.fixture(scope="session")
def meta(game) -> GameMeta:
    return GameMeta.for_game(game, "teacher:5", created=CREATED)


@pytest.fixture
def arrays(game) -> dict[str, np.ndarray]:
    return {k: np.array(v) for k, v in game.recording.arrays().items()}


@pytest.fixture
def meta_dict(meta) -> dict:
    return json.loads(meta.model_dump_json())
