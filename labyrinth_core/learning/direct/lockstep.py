"""The trials of a curve learning together: one Q-learner per board of a `BatchedGame`.

Each learner plays its games one after the other with its own cells in a shared `QTable` and
its own random numbers: the uniforms of game g come from a generator seeded by (its seed, g)
alone, so a learner's games are the same whichever learners step beside it, and a run stopped
at game boundaries resumes to the same numbers. The step is vectorised over the learners: the
only per-learner Python is a dict lookup of the new cell, and the creation of cells.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from ...sim.batched_game import GOAL, HOLE, BatchedGame
from .cells import StateCells
from .config import DirectQConfig
from .table import QTable, action_deltas, softmax_choice, td_targets

UNIFORMS_PER_DRAW = 4096  # a learner's uniforms are drawn in blocks (a block per 68 s of play)


@dataclass
class GameRecord:
    """One finished game of one learner."""

    time: float  # game clock with penalties, s
    completed: bool
    steps: int


@dataclass
class LearnerRun:
    """One learner (a trial): its seed, the games it has played, the games it is to play."""

    seed: Sequence[int]
    games: int
    played: list[GameRecord] = field(default_factory=list)

    def game_rng(self, game: int) -> np.random.Generator:
        return np.random.default_rng(np.random.SeedSequence([*self.seed, game]))


@dataclass
class LockstepStats:
    learn_steps: int = 0  # learner steps (boards playing) taken
    batch_steps: int = 0


def play_curves(
    game: BatchedGame, cells: StateCells, table: QTable, cfg: DirectQConfig, runs: Sequence[LearnerRun],
    on_game: Callable[[int, GameRecord], None] | None = None, pause: Callable[[], bool] | None = None,
    stats: LockstepStats | None = None, max_batch_steps: int | None = None,
) -> LockstepStats:
    """Play every run's remaining games; learner b is board b and table learner b.

    `on_game(b, record)` is told of every finished game. When `pause()` turns true, no learner
    starts another game and the call returns once every game under way has finished (the
    runs then stand at game boundaries: a checkpoint can be taken and the call repeated).
    `max_batch_steps` stops the call after that many steps, games unfinished (for benchmarks)."""
    n = game.n
    if len(runs) != n or table.n_learners != n:
        raise ValueError(f"{len(runs)} runs and {table.n_learners} table learners for {n} boards")
    stats = stats or LockstepStats()
    deltas = action_deltas(cfg.tilt_step)
    per_cm = cfg.reward_per_cm * 100.0  # the path's arc length is in metres
    uniforms = np.zeros((n, UNIFORMS_PER_DRAW))
    used = np.zeros(n, dtype=np.intp)
    rngs: list[np.random.Generator | None] = [None] * n
    boards = np.arange(n)
    gkeys = np.zeros(n, dtype=np.int64)
    rows = np.zeros(n, dtype=np.intp)

    def start(ready: list[int]) -> None:
        game.start(ready)
        k = cells.keys(game.states())
        for b in ready:
            rngs[b] = runs[b].game_rng(len(runs[b].played))
            uniforms[b] = rngs[b].random(UNIFORMS_PER_DRAW)
            used[b] = 0
            gkeys[b] = table.global_keys(k)[b]
            rows[b] = table.rows.get(int(gkeys[b]), 0)

    start([b for b in range(n) if len(runs[b].played) < runs[b].games])
    gamma, step_reward = cfg.gamma, cfg.step_reward
    while game.playing.any() and (max_batch_steps is None or stats.batch_steps < max_batch_steps):
        playing = game.playing
        all_playing = bool(playing.all())
        # Choose: soft-max over each learner's Q row of its current cell.
        if used.max() >= UNIFORMS_PER_DRAW:
            for b in np.flatnonzero(used >= UNIFORMS_PER_DRAW).tolist():
                uniforms[b] = rngs[b].random(UNIFORMS_PER_DRAW) if rngs[b] is not None else 0.0
                used[b] = 0
        u = uniforms[boards, used]
        used += playing
        q = table.q
        actions = softmax_choice(q[rows], u, cfg.q_init, cfg.tau)
        arc_before = game.arc
        events = game.step(game.tilt + deltas[actions])
        # Reward: cm along the path x 10 - 1 per step; a hole and the goal end the look-ahead.
        reward = game.arc_end - arc_before
        reward *= per_cm
        reward += step_reward
        next_gkeys = table.global_keys(cells.keys(game.states()))
        next_rows = table.lookup(next_gkeys.tolist())
        targets = q[next_rows].max(axis=1)
        targets *= gamma
        targets += reward
        if events.any():
            hole = (events & HOLE) != 0
            goal = (events & GOAL) != 0
            reward[hole] = cfg.hole_reward
            reward[goal] = cfg.goal_reward
            targets = td_targets(reward, targets, hole | goal)
        # Update the cells just left, creating those updated for the first time.
        new = rows == 0
        if not all_playing:
            new &= playing
        if new.any():
            fresh = np.flatnonzero(new)
            created = table.create(gkeys[fresh].tolist())
            rows[fresh] = created
            same = next_gkeys[fresh] == gkeys[fresh]  # the cell just left is the cell entered
            next_rows[fresh[same]] = created[same]
        if all_playing:
            table.update(rows, actions, targets)
            stats.learn_steps += n
        else:
            on = np.flatnonzero(playing)
            table.update(rows[on], actions[on], targets[on])
            stats.learn_steps += len(on)
        stats.batch_steps += 1
        rows, gkeys = next_rows, next_gkeys
        ended = playing & ~game.playing
        if ended.any():
            clock = game.clock()
            ready = []
            for b in np.flatnonzero(ended).tolist():
                rec = GameRecord(time=round(float(clock[b]), 9), completed=bool(events[b] & GOAL),
                                 steps=int(game.steps[b]))
                runs[b].played.append(rec)
                rngs[b] = None
                if on_game is not None:
                    on_game(b, rec)
                if len(runs[b].played) < runs[b].games and not (pause is not None and pause()):
                    ready.append(b)
            start(ready)
    return stats

