"""The direct Q-learning baseline as a session's learner, and the greedy player of its table.

One learner on a `BatchedGame` of one board, stepped by `lockstep.play_curves` one game per call
(it pauses after every game), exactly as a trial of `experiment compare` learns: its game g's
random numbers come from (seed, the learner's key, trial 0, g), so a session of seed S plays the
numbers of that experiment's trial 0 with seed S. direct-observed first runs the session's
demonstrations through the Q update (`observed_passes` passes).
"""

from __future__ import annotations

import time

import numpy as np

from ..learning.direct.cells import StateCells
from ..learning.direct.checkpoint import load_state, state_arrays
from ..learning.direct.lockstep import GameRecord, LearnerRun, play_curves
from ..learning.direct.table import QTable, action_deltas
from ..learning.registry import REGISTRY
from ..sim.batched_game import BatchedGame
from ..sim.game import Observation
from .config import SessionConfig, SessionConfigError
from .store import GameRow
from .world import STATE_FORMAT, SessionWorld, check_meta, session_world, trajectory

STAY = 4  # the action that leaves the tilt as it is (see table.action_deltas)


class TracedGame(BatchedGame):
    """A batched game that keeps board 0's path since its last start (for the board's replay).

    After a hole or a reset the ball is shown where the rules put it back, not in the hole."""

    def start(self, boards: list[int]) -> None:
        super().start(boards)
        if 0 in boards:
            self.trace: list[tuple[float, float, float, float, float]] = []

    def step(self, commands: np.ndarray) -> np.ndarray:
        events = super().step(commands)
        if self.playing[0] or events[0]:
            (x, y), (tx, ty) = self.sim.position[0], self.tilt[0]
            self.trace.append((float(self.steps[0]) * self.dt, float(x), float(y), float(tx), float(ty)))
        return events

    def trajectory(self) -> dict[str, np.ndarray]:
        a = np.array(self.trace, dtype=np.float64).reshape(-1, 5)
        return trajectory(a[:, 0], a[:, 1:3], a[:, 3:5])


class DirectSessionLearner:
    def __init__(self, config: SessionConfig, demo_ids: list[str], world: SessionWorld | None = None) -> None:
        self.config = config
        self.demo_ids = list(demo_ids)
        self.world = w = world or session_world(config)
        self.game = TracedGame(w.maze, 1, w.rules, w.physics, progress=w.progress)
        self.cells = StateCells(w.maze, config.direct, self.game.max_tilt)
        self.table = QTable(config.direct, 1, self.cells.n_cells)
        self.run = LearnerRun(seed=(config.seed, REGISTRY[config.learner].key, 0), games=config.games)
        self._ready = False  # the table holds what it starts from (direct-observed: pretrained)

    def _prepare(self) -> None:
        if self._ready:
            return
        if REGISTRY[self.config.learner].observed:
            from ..learning.direct.observed import (  # lazy: the learning stack (numba kernels) loads only when a session plays
                game_transitions,
                pretrain,
            )

            w = self.world
            games = [
                game_transitions(w.demos.load(i, w.maze), w.maze, self.cells, self.config.direct, w.progress)
                for i in self.demo_ids
            ]
            pretrain(self.table, 0, games, self.config.direct.observed_passes)
        self._ready = True

    def play(self, game: int) -> tuple[GameRow, dict[str, np.ndarray] | None]:
        if game != len(self.run.played) or game >= self.config.games:
            raise ValueError(
                f"the direct learner stands at game {len(self.run.played)} of {self.config.games}, not at game {game}"
            )
        self._prepare()
        got: dict = {}

        def ended(b: int, rec: GameRecord) -> None:  # before any new game resets the board's counters
            got.update(hole_falls=int(self.game.hole_falls[b]), resets=int(self.game.resets[b]))

        t0 = time.perf_counter()
        play_curves(
            self.game, self.cells, self.table, self.config.direct, [self.run], on_game=ended, pause=lambda: True
        )
        rec = self.run.played[-1]
        row = GameRow(
            game=game,
            time=rec.time,
            completed=rec.completed,
            primitives=None,
            wall_s=round(time.perf_counter() - t0, 4),
            **got,
        )
        return row, self.game.trajectory()

    def state(self) -> tuple[dict[str, np.ndarray], dict]:
        self._prepare()
        arrays = state_arrays([self.run], self.table)  # the direct learner's one checkpoint format
        return arrays, {
            "format": STATE_FORMAT,
            "learner": self.config.learner,
            "games": len(self.run.played),
            "n_cells": self.cells.n_cells,
        }

    def load(self, arrays: dict[str, np.ndarray], meta: dict) -> None:
        check_meta(meta, self.config.learner)
        table, run = QTable(self.config.direct, 1, self.cells.n_cells), LearnerRun(self.run.seed, self.run.games)
        if meta.get("n_cells") == self.cells.n_cells:
            load_state(arrays, [run], table)  # old sessions' checkpoints (no falls, no resets) too
        if meta.get("n_cells") != self.cells.n_cells or len(run.played) != meta.get("games"):
            raise SessionConfigError(
                f"the checkpoint's table ({meta.get('n_cells')} cells, {meta.get('games')} "
                f"games) does not fit this maze's ({self.cells.n_cells} cells)"
            )
        self.table = table
        self.run.played[:] = run.played
        self._ready = True

    def practised(self) -> GreedyTablePolicy:
        self._prepare()
        return GreedyTablePolicy(self.table, self.cells, self.config.direct.tilt_step)


class GreedyTablePolicy:
    """A `Policy` that takes the best action of a direct Q table in the ball's cell (no exploration);
    in a cell the table never visited it holds the tilt."""

    def __init__(self, table: QTable, cells: StateCells, tilt_step: float) -> None:
        self.table, self.cells = table, cells
        self.deltas = action_deltas(tilt_step)

    def reset(self, seed: int | None = None) -> None:
        """Nothing to reset: the policy is deterministic."""

    def act(self, obs: Observation) -> tuple[float, float]:
        state = np.array([*obs.position, *obs.velocity, *obs.tilt], dtype=float)[:, None]
        key = int(self.table.global_keys(self.cells.keys(state))[0])
        row = self.table.index.get(key)
        a = int(np.argmax(self.table.q[row])) if row else STAY
        dx, dy = self.deltas[a]
        return obs.tilt[0] + float(dx), obs.tilt[1] + float(dy)
