"""The direct Q-learner's numbers, pinned: a short lockstep run and a pre-training give, bit for bit,
what the code gave before it was made faster (issue 12).

The hashes were computed with the unchanged learner (main at f54a891: a dict of cells, one
`dict.get` per learner per step) and written here as literals; the lockstep run's were computed
again when the game protocol changed (a failed ball is put back past the farthest point it had
reached: learner 3's first game changes), and the table's once more when a reset stopped carrying
Chipmunk's position correction into the ball's next step (the games are unchanged; a few Q values
move in their last digits). A change to the learner's speed or
memory must leave them alone; a change to what it learns must say so and update them.
"""

from __future__ import annotations

import hashlib

import numpy as np

from labyrinth_core.demos.store import DemoStore
from labyrinth_core.learning.build import database
from labyrinth_core.learning.direct.cells import StateCells
from labyrinth_core.learning.direct.config import DirectQConfig
from labyrinth_core.learning.direct.lockstep import LearnerRun, LockstepStats, play_curves
from labyrinth_core.learning.direct.observed import game_transitions, pretrain
from labyrinth_core.learning.direct.table import QTable
from labyrinth_core.sim.batched_game import BatchedGame
from labyrinth_core.sim.game import GameRules
from labyrinth_core.sim.maze import Maze, load_maze
from labyrinth_core.sim.progress import PathProgress

CFG = DirectQConfig()


def _table_hash(table: QTable) -> str:
    keys, q = table.export()
    return hashlib.sha256(
        keys.astype(np.int64).tobytes() + np.ascontiguousarray(q, dtype=np.float64).tobytes()
    ).hexdigest()


def test_four_learners_three_games_on_brio_easy_are_bit_identical_to_the_pinned_run() -> None:
    maze = load_maze("brio-easy")
    game = BatchedGame(maze, 4, GameRules(max_game_seconds=60.0))  # games with hole falls and resets
    cells = StateCells(maze, CFG, game.max_tilt)
    table = QTable(CFG, 4, cells.n_cells)
    runs = [LearnerRun(seed=(7, b), games=3) for b in range(4)]
    stats = play_curves(game, cells, table, CFG, runs, stats=LockstepStats())
    played = [[(g.time, g.completed, g.steps) for g in r.played] for r in runs]
    assert played == [
        [(60.0, False, 2400), (60.0, False, 2400), (65.8, False, 2148)],
        [(69.85, False, 2991), (60.0, False, 3000), (66.5, False, 2790)],
        [(60.0, False, 2400), (60.0, False, 3000), (62.65, False, 2559)],
        [(60.283333333, False, 2417), (60.0, False, 3000), (60.0, False, 2400)],
    ]
    games = hashlib.sha256()
    for r in runs:
        for g in r.played:
            games.update(np.array([g.time, float(g.completed), float(g.steps)]).tobytes())
    assert games.hexdigest() == "e33edf653464d06e9339be1a04ad1d6e0a0fd1eb04721cb7a293d2cae04c2bb9"
    assert stats.learn_steps == 31505
    assert table.cells_of().tolist() == [2852, 4088, 3486, 3532]
    assert _table_hash(table) == "7ba1c38beae6b66ad9aab4080a0e8b609d25cc18c566b33ec60b917976d367ad"


def test_pre_training_on_two_teacher_games_is_bit_identical_to_the_pinned_table(maze: Maze) -> None:
    store = DemoStore()
    entries = database(store, maze, "teacher")[:2]
    assert [e.id for e in entries] == ["teacher-0-000", "teacher-0-001"]
    cells = StateCells(maze, CFG, 0.14)
    observed = [game_transitions(store.load(e.id, maze), maze, cells, CFG, PathProgress(maze)) for e in entries]
    table = QTable(CFG, 3, cells.n_cells)
    assert (pretrain(table, 2, observed, 3), pretrain(table, 0, observed[:1], 2)) == (8313, 2970)
    assert table.cells_of().tolist() == [564, 0, 1087]
    assert _table_hash(table) == "677702e19456d0c6847a633f4984d316eb46c65c63096ecaf377d09d4e4ac8c5"
