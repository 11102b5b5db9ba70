"""The trials of a curve learning together: one Q-learner per board of a `BatchedGame`.

Each learner plays its games one after the other with its own cells in a shared `QTable` and
its own random numbers: the uniforms of game g come from a generator seeded by (its seed, g)
alone, so a learner's games are the same whichever learners step beside it, and a run stopped
at game boundaries resumes to the same numbers. The step is vectorised over the learners: the
only per-learner Python is the index's dict lookup of the new cells, and the creation of cells.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from ...sim.batched_game import GOAL, HOLE, BatchedGame
from .cells import CellKeys, StateCells
from .config import DirectQConfig
from .table import N_ACTIONS, QTable, SoftMax, action_deltas, td_targets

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
    uniforms_flat = uniforms.reshape(-1)  # a view: board b's uniform i is at b * UNIFORMS_PER_DRAW + i
    first_uniform = np.arange(n, dtype=np.intp) * UNIFORMS_PER_DRAW
    next_uniform = first_uniform.copy()  # where each board's next uniform is in uniforms_flat
    refill_in = 0  # steps before any board can have used its whole block (a board uses one per step)
    rngs: list[np.random.Generator | None] = [None] * n
    # Buffers kept across steps; the state is read in place from the simulator's storage.
    soft_max = SoftMax(n, cfg.q_init, cfg.tau)
    next_q = np.empty((n, N_ACTIONS))
    keys_of = CellKeys(cells, table.global_keys(np.zeros(n, dtype=np.int64)))
    motion, tilt = game.sim.motion_rows, game.sim.tilt_rows
    gkeys = np.zeros(n, dtype=np.int64)
    rows = np.zeros(n, dtype=np.intp)

    def start(ready: list[int]) -> None:
        game.start(ready)
        k = keys_of(motion, tilt)
        for b in ready:
            rngs[b] = runs[b].game_rng(len(runs[b].played))
            uniforms[b] = rngs[b].random(UNIFORMS_PER_DRAW)
            next_uniform[b] = first_uniform[b]
            gkeys[b] = k[b]
            rows[b] = table.index.get(int(gkeys[b]))

    start([b for b in range(n) if len(runs[b].played) < runs[b].games])
    gamma, step_reward = cfg.gamma, cfg.step_reward
    while game.n_playing and (max_batch_steps is None or stats.batch_steps < max_batch_steps):
        playing = game.playing
        all_playing = game.n_playing == n
        # Choose: soft-max over each learner's Q row of its current cell.
        if refill_in <= 0:
            used = next_uniform - first_uniform
            for b in np.flatnonzero(used >= UNIFORMS_PER_DRAW).tolist():
                uniforms[b] = rngs[b].random(UNIFORMS_PER_DRAW) if rngs[b] is not None else 0.0
                next_uniform[b] = first_uniform[b]
            refill_in = UNIFORMS_PER_DRAW - int((next_uniform - first_uniform).max())
        refill_in -= 1
        u = uniforms_flat[next_uniform]
        next_uniform += playing
        q = table.q
        actions = soft_max.choose(q.take(rows, axis=0, out=soft_max.rows), u)
        arc_before = game.arc
        events = game.step(game.tilt + deltas.take(actions, axis=0))
        # Reward: cm along the path x 10 - 1 per step; a hole and the goal end the look-ahead.
        reward = game.arc_end - arc_before
        reward *= per_cm
        reward += step_reward
        next_gkeys = keys_of(motion, tilt)
        next_rows = table.lookup(next_gkeys)
        targets = q.take(next_rows, axis=0, out=next_q).max(axis=1)
        targets *= gamma
        targets += reward
        any_event = game.eventful and bool(np.count_nonzero(events))
        if any_event:
            hole = (events & HOLE) != 0
            goal = (events & GOAL) != 0
            reward[hole] = cfg.hole_reward
            reward[goal] = cfg.goal_reward
            targets = td_targets(reward, targets, hole | goal)
        # Update the cells just left, creating those updated for the first time.
        fresh = (rows == 0).nonzero()[0]
        if not all_playing:
            fresh = fresh[playing[fresh]]
        if fresh.size:
            rows[fresh] = table.create(gkeys[fresh].tolist())
            # A learner that stayed in a cell just created enters it again (the lookup found no row).
            np.copyto(next_rows, rows, where=next_gkeys == gkeys)
        flat = rows * N_ACTIONS
        flat += actions
        if all_playing:
            table.update_flat(flat, targets)
            stats.learn_steps += n
        else:
            on = playing.nonzero()[0]
            table.update_flat(flat[on], targets[on])
            stats.learn_steps += len(on)
        stats.batch_steps += 1
        rows, gkeys = next_rows, next_gkeys
        if not any_event:  # games end only at an event (the goal, the clock cap)
            continue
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
