"""`labyrinth bench qlearn`: the direct Q-learners' speed on the batched simulator, learning included.

30 learners (by default) play the first `steps` control steps of their first game in lockstep
(`learning.direct.lockstep`: the first minute of play, where the table grows fastest), timed by
this process's CPU time (one core). The batched simulator's own share is timed in the same run,
around each of its steps, so both rates come from the very same trajectories: the ratio is what
learning and the game protocol cost on top of the physics. The numba kernels are loaded (or
compiled) by a short warm-up run first: their one-off cost is not the learners' speed.

A second, identical run splits a step's time (`time_shares`, by the wall clock, which is cheap
to read around every part): Chipmunk (the substeps and the transfers of forces and states,
with the Python calls around them), the simulator's arithmetic around it (the tilt, the
forces, the states read back and the hole test: numba), the game protocol (numba, and the rare
moves in Python) and learning (the soft-max, keys, lookup, targets, update: numba, and the
loop in Python).
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from ..learning.direct.cells import StateCells
from ..learning.direct.config import DirectQConfig
from ..learning.direct.lockstep import LearnerRun, LockstepStats, play_curves
from ..learning.direct.table import QTable
from ..sim import batched
from ..sim.batched_game import BatchedGame
from ..sim.game import GameRules
from ..sim.maze import load_maze
from ..sim.progress import PathProgress


def _setup(maze_name: str, learners: int, seed: int, progress: PathProgress | None = None):
    maze = load_maze(maze_name)
    cfg = DirectQConfig()
    game = BatchedGame(maze, learners, GameRules(max_game_seconds=1e6), progress=progress or PathProgress(maze))
    cells = StateCells(maze, cfg, game.max_tilt)
    table = QTable(cfg, learners, cells.n_cells)
    runs = [LearnerRun(seed=(seed, b), games=1) for b in range(learners)]
    return maze, cfg, game, cells, table, runs


def _timed(fn: Callable, clock: Callable[[], float], total: list[float]) -> Callable:
    def timed(*args):
        t = clock()
        out = fn(*args)
        total[0] += clock() - t
        return out

    return timed


def bench_qlearn(maze_name: str, learners: int = 30, steps: int = 3600, seed: int = 0) -> dict:
    maze, cfg, game, cells, table, runs = _setup(maze_name, learners, seed)
    _, _, wgame, wcells, wtable, wruns = _setup(maze_name, 1, seed, game.progress)
    play_curves(wgame, wcells, wtable, cfg, wruns, max_batch_steps=3)  # load the kernels
    sim_seconds = [0.0]
    game.sim.step = _timed(game.sim.step, time.process_time, sim_seconds)  # this run's simulator only
    t0 = time.process_time()
    stats = play_curves(game, cells, table, cfg, runs, stats=LockstepStats(), max_batch_steps=steps)
    learn_seconds = time.process_time() - t0
    learn_rate = stats.learn_steps / learn_seconds
    sim_rate = learners * stats.batch_steps / sim_seconds[0]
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
        "time_shares": _time_shares(maze_name, learners, steps, seed, game.progress),
    }


def _time_shares(maze_name: str, learners: int, steps: int, seed: int, progress: PathProgress) -> dict[str, float]:
    """Fractions of a lockstep step's time: chipmunk, sim_arithmetic, protocol, learning."""
    _, cfg, game, cells, table, runs = _setup(maze_name, learners, seed, progress)
    clock = time.perf_counter
    sim, step, arith = [0.0], [0.0], [0.0]
    game.sim.step = _timed(game.sim.step, clock, sim)
    game.step = _timed(game.step, clock, step)
    kernels = batched._before_chipmunk, batched._take_states
    batched._before_chipmunk, batched._take_states = (_timed(k, clock, arith) for k in kernels)
    try:
        t0 = clock()
        play_curves(game, cells, table, cfg, runs, max_batch_steps=steps)
        total = clock() - t0
    finally:
        batched._before_chipmunk, batched._take_states = kernels
    parts = {
        "chipmunk": sim[0] - arith[0],
        "sim_arithmetic": arith[0],
        "protocol": step[0] - sim[0],
        "learning": total - step[0],
    }
    return {k: round(float(np.clip(v / total, 0.0, 1.0)), 3) for k, v in parts.items()}
