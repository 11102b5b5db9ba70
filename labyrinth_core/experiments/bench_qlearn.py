"""`labyrinth bench qlearn`: the direct Q-learners' speed on the batched simulator, learning included.

30 learners (by default) play the first `steps` control steps of their first game in lockstep
(`learning.direct.lockstep`; the first minute of play, where the table grows fastest); then, in the same run, the batched simulator alone steps
the same number of boards and steps under uniformly random actions of the same kind (tilt
changes of -step, 0, +step), resetting fallen balls to the start. Both are timed by this
process's CPU time (one core): the ratio is what learning and the game protocol cost on top.
"""

from __future__ import annotations

import time

import numpy as np

from ..learning.direct.cells import StateCells
from ..learning.direct.config import DirectQConfig
from ..learning.direct.lockstep import LearnerRun, LockstepStats, play_curves
from ..learning.direct.table import QTable, action_deltas
from ..sim.batched import BatchedBoardSim
from ..sim.batched_game import BatchedGame
from ..sim.game import GameRules
from ..sim.maze import load_maze
from ..sim.physics import BoardState
from ..sim.progress import PathProgress


def bench_qlearn(maze_name: str, learners: int = 30, steps: int = 3600, seed: int = 0) -> dict:
    maze = load_maze(maze_name)
    cfg = DirectQConfig()
    game = BatchedGame(maze, learners, GameRules(max_game_seconds=1e6), progress=PathProgress(maze))
    cells = StateCells(maze, cfg, game.sim.config.max_tilt)
    table = QTable(cfg, learners, cells.n_cells)
    runs = [LearnerRun(seed=(seed, b), games=1) for b in range(learners)]
    t0 = time.process_time()
    stats = play_curves(game, cells, table, cfg, runs, stats=LockstepStats(), max_batch_steps=steps)
    learn_s = time.process_time() - t0
    sim_s = _time_sim_alone(maze, learners, stats.batch_steps, cfg.tilt_step, seed)
    learn_rate = stats.learn_steps / learn_s
    sim_rate = learners * stats.batch_steps / sim_s
    return {
        "maze": maze.name,
        "learners": learners,
        "learn_steps": stats.learn_steps,
        "learn_steps_per_s": round(learn_rate),
        "sim_steps_per_s": round(sim_rate),
        "ratio": round(learn_rate / sim_rate, 3),
        "table_cells": table.cells,
        "bytes_per_cell": round(table.bytes_per_cell(), 1),
        "clock": "process",
    }


def _time_sim_alone(maze, boards: int, steps: int, tilt_step: float, seed: int) -> float:  # noqa: ANN001 - Maze
    """CPU seconds of `steps` batched steps under random tilt changes (commands drawn beforehand)."""
    sim = BatchedBoardSim(maze, boards)
    rng = np.random.default_rng(seed)
    deltas = action_deltas(tilt_step)
    actions = rng.integers(0, len(deltas), size=(steps, boards))
    start = BoardState(position=maze.start)
    t0 = time.process_time()
    for k in range(steps):
        sim.step(sim.tilt + deltas[actions[k]])
        if sim.n_fallen:
            fallen = np.flatnonzero(sim.hole >= 0)
            sim.reset([start] * len(fallen), fallen)
    return time.process_time() - t0
