"""`bench sim`'s measurements: how fast the simulators step on this machine.

In one run: control steps per second of the single board (`BoardSim`) driven by a constant
policy, and board-steps per second of the batched simulator at B = 30 and B = 256 driven by a
random policy, each as a ratio to the single board; also the single board inside the full game
protocol (`Game`), and how much of each step is Chipmunk's own work (the rest is Python and
numpy around it). Each figure is the best of several short timed rounds, taken in turn so that
other load on the machine hits all of them alike; short rounds and the best of them make the
figures robust to other processes sharing the cores.
"""

from __future__ import annotations

import platform
import time
from collections.abc import Callable

import numpy as np
from pymunk._chipmunk_cffi import lib
from tqdm import tqdm

from ..policies.basic import MAX_TILT, ConstantPolicy, RandomPolicy
from ..sim.batched import BatchedBoardSim
from ..sim.game import Game, GameRules, Observation
from ..sim.maze import Maze
from ..sim.physics import BoardSim

# The figures time the CPU this process used (`time.process_time`): on a machine shared with
# other work, wall time measures the other work too. `clock="wall"` switches to wall time.
CLOCKS: dict[str, Callable[[], float]] = {"process": time.process_time, "wall": time.perf_counter}


class _SingleRun:
    """BoardSim driven through the Policy protocol by a constant policy; a fall restarts the ball."""

    def __init__(self, maze: Maze, command: tuple[float, float], timer: Callable[[], float]) -> None:
        self.sim = BoardSim(maze)
        self.policy = ConstantPolicy(*command)
        self._obs = Observation
        self.steps = 0
        self.falls = 0
        self.timer = timer

    def run(self, n: int) -> float:
        sim, act, obs_type = self.sim, self.policy.act, self._obs
        dt = sim.config.dt
        k0 = self.steps
        obs = obs_type(sim.position, sim.velocity, sim.tilt, k0 * dt)
        clock = self.timer
        t0 = clock()
        for k in range(k0 + 1, k0 + n + 1):
            cx, cy = act(obs)
            if sim.step(cx, cy) >= 0:
                sim.reset()
                self.falls += 1
            obs = obs_type(sim.position, sim.velocity, sim.tilt, k * dt)
        elapsed = clock() - t0
        self.steps += n
        return elapsed


class _GameRun:
    """The whole game protocol (rules, recording) around the single board, as `run_game` plays it."""

    def __init__(self, maze: Maze, command: tuple[float, float], timer: Callable[[], float]) -> None:
        self.game = Game(maze, GameRules(max_game_seconds=1e9))  # never given up: the clock is not the point
        self.policy = ConstantPolicy(*command)
        self.steps = 0
        self.falls = 0
        self.timer = timer

    def run(self, n: int) -> float:
        game, act = self.game, self.policy.act
        if game.steps > 200_000:  # keep the recording's memory bounded
            game.reset()
        step, observe = game.step, game.observation
        obs = observe()
        clock = self.timer
        t0 = clock()
        for _ in range(n):
            cx, cy = act(obs)
            step(cx, cy)
            obs = observe()
            if game.completed:
                game.reset()
                obs = observe()
        elapsed = clock() - t0
        self.steps += n
        return elapsed


class _BatchedRun:
    """BatchedBoardSim driven by a vectorised `random` policy (a seeded random walk of each
    board's command, as policies.basic.RandomPolicy); fallen boards restart at the start."""

    def __init__(
        self, maze: Maze, n_boards: int, seed: int, balls_per_space: int | None, timer: Callable[[], float]
    ) -> None:
        kw = {} if balls_per_space is None else {"balls_per_space": balls_per_space}
        self.sim = BatchedBoardSim(maze, n_boards, **kw)
        self.n = n_boards
        self.rng = np.random.default_rng(seed)
        self.cmd = np.zeros((n_boards, 2))
        self.step_size = RandomPolicy().step_size
        self.max_tilt = MAX_TILT
        self.steps = 0
        self.falls = 0
        self.timer = timer

    def run(self, n: int) -> float:
        sim, rng, cmd, n_boards = self.sim, self.rng, self.cmd, self.n
        sigma, m = self.step_size, self.max_tilt
        clock = self.timer
        t0 = clock()
        for _ in range(n):
            cmd += rng.normal(0.0, sigma, (n_boards, 2))
            np.clip(cmd, -m, m, out=cmd)
            hole = sim.step(cmd)
            if sim.n_fallen:
                fallen = np.flatnonzero(hole >= 0)
                sim.reset(boards=fallen)
                self.falls += len(fallen)
        elapsed = clock() - t0
        self.steps += n
        return elapsed


def _best_of(repeats: int, fn: Callable[[], float]) -> float:
    return min(fn() for _ in range(repeats))


def _chipmunk_share_single(run: _SingleRun, n: int = 500, repeats: int = 7) -> float:
    """µs per control step spent in cpSpaceStep, timed on the board's current state (best of repeats)."""
    sim = run.sim
    state = sim.state
    sp, h, subs = sim._space_ptr, sim._h, sim.config.substeps

    def once() -> float:
        clock = run.timer
        t0 = clock()
        for _ in range(n):
            for _ in range(subs):
                lib.cpSpaceStep(sp, h)
        return (clock() - t0) / n * 1e6

    share = _best_of(repeats, once)
    sim.reset(state)
    return share


def _chipmunk_share_batched(run: _BatchedRun, n: int = 20, repeats: int = 7) -> float:
    """µs per control step spent in Chipmunk (forces in, substeps, states out), all spaces."""
    sim = run.sim
    h, subs = sim._h, sim.config.substeps
    states = [sim.state(b) for b in range(sim.n)]

    def once() -> float:
        clock = run.timer
        t0 = clock()
        for _ in range(n):
            for grp in sim.groups:
                for _ in range(subs):
                    grp.force_io.set()
                    lib.cpSpaceStep(grp.space_ptr, h)
                grp.state_io.get()
        return (clock() - t0) / n * 1e6

    share = _best_of(repeats, once)
    sim.reset(states)
    return share


def measure_sim(
    maze: Maze,
    rounds: int = 15,
    round_seconds: float = 0.1,
    constant: tuple[float, float] = (0.02, 0.01),
    balls_per_space: int | None = None,
    seed: int = 0,
    progress: bool = False,
    clock: str = "process",
) -> dict:
    """Run the simulator benchmark; returns the flat figures `bench sim --json` prints."""
    timer = CLOCKS[clock]

    runs: dict[str, _SingleRun | _GameRun | _BatchedRun] = {
        "single": _SingleRun(maze, constant, timer),
        "game": _GameRun(maze, constant, timer),
        "b30": _BatchedRun(maze, 30, seed, balls_per_space, timer),
        "b256": _BatchedRun(maze, 256, seed + 1, balls_per_space, timer),
    }
    boards = {"single": 1, "game": 1, "b30": 30, "b256": 256}
    # Calibrate: how many steps make one round of about round_seconds (also warms up).
    steps: dict[str, int] = {}
    for key, run in runs.items():
        n = max(1, 2000 // boards[key])
        elapsed = run.run(n)
        steps[key] = max(10, int(n * round_seconds / max(elapsed, 1e-9)))
    best = {key: 0.0 for key in runs}
    for _ in tqdm(range(rounds), desc="bench sim", unit="round", disable=not progress, leave=False):
        for key, run in runs.items():
            rate = steps[key] * boards[key] / run.run(steps[key])
            best[key] = max(best[key], rate)
    single = best["single"]
    single_chip = _chipmunk_share_single(runs["single"])
    out: dict = {
        "single_steps_per_s": round(single),
        "b30_board_steps_per_s": round(best["b30"]),
        "b30_ratio": round(best["b30"] / single, 3),
        "b256_board_steps_per_s": round(best["b256"]),
        "b256_ratio": round(best["b256"] / single, 3),
        "single_us_per_step": round(1e6 / single, 3),
        "game_steps_per_s": round(best["game"]),
        "single_chipmunk_us_per_step": round(single_chip, 3),
    }
    for key in ("b30", "b256"):
        run = runs[key]
        step_us = boards[key] * 1e6 / best[key]
        chip = _chipmunk_share_batched(run)
        out[f"{key}_us_per_step"] = round(step_us, 3)
        out[f"{key}_chipmunk_us_per_step"] = round(chip, 3)
        out[f"{key}_spaces"] = len(run.sim.groups)
        out[f"{key}_hole_falls"] = run.falls
    out.update(
        {
            "maze": maze.name,
            "single_policy": f"constant:{constant[0]},{constant[1]}",
            "batched_policy": "random",
            "single_hole_falls": runs["single"].falls,
            "rounds": rounds,
            "round_seconds": round_seconds,
            "clock": clock,
            "substeps": runs["single"].sim.config.substeps,
            "python": platform.python_version(),
            "machine": platform.machine(),
        }
    )
    return out
