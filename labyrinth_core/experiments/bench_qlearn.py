"""`labyrinth bench qlearn`: the direct Q-learners' speed on the batched simulator, learning included.

30 learners (by default) play the first `steps` control steps of their first game in lockstep
(`learning.direct.lockstep`: the first minute of play, where the table grows fastest), timed by
this process's CPU time (one core). The batched simulator's own share is timed in the same run,
around each of its steps, so both rates come from the very same trajectories: the ratio is what
learning and the game protocol cost on top of the physics.
"""

from __future__ import annotations

import time

import numpy as np

from ..learning.direct.cells import StateCells
from ..learning.direct.config import DirectQConfig
from ..learning.direct.lockstep import LearnerRun, LockstepStats, play_curves
from ..learning.direct.table import QTable
from ..sim.batched_game import BatchedGame
from ..sim.game import GameRules
from ..sim.maze import load_maze
from ..sim.progress import PathProgress


def bench_qlearn(maze_name: str, learners: int = 30, steps: int = 3600, seed: int = 0) -> dict:
    maze = load_maze(maze_name)
    cfg = DirectQConfig()
    game = BatchedGame(maze, learners, GameRules(max_game_seconds=1e6), progress=PathProgress(maze))
    cells = StateCells(maze, cfg, game.max_tilt)
    table = QTable(cfg, learners, cells.n_cells)
    runs = [LearnerRun(seed=(seed, b), games=1) for b in range(learners)]
    sim_seconds = 0.0
    sim_step = game.sim.step

    def timed_sim_step(commands: np.ndarray) -> np.ndarray:
        nonlocal sim_seconds
        t = time.process_time()
        holes = sim_step(commands)
        sim_seconds += time.process_time() - t
        return holes

    game.sim.step = timed_sim_step  # this run's simulator only
    t0 = time.process_time()
    stats = play_curves(game, cells, table, cfg, runs, stats=LockstepStats(), max_batch_steps=steps)
    learn_seconds = time.process_time() - t0
    learn_rate = stats.learn_steps / learn_seconds
    sim_rate = learners * stats.batch_steps / sim_seconds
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
