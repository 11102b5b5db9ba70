"""The trials of a curve learning together: one Q-learner per board of a `BatchedGame`.

Each learner plays its games one after the other with its own cells in a shared `QTable` and
its own random numbers: the uniforms of game g come from a generator seeded by (its seed, g)
alone, so a learner's games are the same whichever learners step beside it, and a run stopped
at game boundaries resumes to the same numbers. A step is two numba kernels around the game's
step: `_choose` (every learner's soft-max action and command) and `_learn` (the cells' keys,
the hash lookup, the TD targets, the creation of cells and the update); Python only starts
games, refills the uniforms and reserves the table's room.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

import numba
import numpy as np

from ...sim.batched_game import GOAL, HOLE, RESET, BatchedGame
from .cellindex import find, insert
from .cells import CellKeys, StateCells, cell_key
from .config import DirectQConfig
from .table import N_ACTIONS, QTable, action_deltas, choose, row_max, td_target, update

UNIFORMS_PER_DRAW = 4096  # a learner's uniforms are drawn in blocks (a block per 68 s of play)


@dataclass
class GameRecord:
    """One finished game of one learner."""

    time: float  # game clock with penalties, s
    completed: bool
    steps: int
    falls: int | None = None  # hole falls (None: not recorded, as in runs saved before it was)
    resets: int | None = None  # balls moved on after 15 s without progress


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


class StepParams(NamedTuple):
    """The settings the two kernels read, by name; they take them as one flat array (`array()`),
    read at the indices named below, in this order."""

    per_m: float  # reward per metre along the path (the config's is per cm; the arc length is in metres)
    step_reward: float
    hole_reward: float
    goal_reward: float
    gamma: float
    alpha: float
    q_init: float  # the soft-max's Qinit and temperature
    tau: float
    hole_ends: bool  # a hole ends the look-ahead
    reset_scored: bool  # a reset scores reset_reward and ends the look-ahead where a hole does
    reset_reward: float

    @classmethod
    def of(cls, cfg: DirectQConfig) -> StepParams:
        return cls(
            per_m=cfg.reward_per_cm * 100.0,
            step_reward=cfg.step_reward,
            hole_reward=cfg.hole_reward,
            goal_reward=cfg.goal_reward,
            gamma=cfg.gamma,
            alpha=cfg.alpha,
            q_init=cfg.q_init,
            tau=cfg.tau,
            hole_ends=cfg.hole_ends_lookahead,
            reset_scored=cfg.reset_reward is not None,
            reset_reward=cfg.reset_reward or 0.0,
        )

    def array(self) -> np.ndarray:
        return np.array(self, dtype=np.float64)


# Where each of StepParams' settings is in the kernels' `params` array (tests check the order).
(
    PER_M,
    STEP_REWARD,
    HOLE_REWARD,
    GOAL_REWARD,
    GAMMA,
    ALPHA,
    Q_INIT,
    TAU,
    HOLE_ENDS,
    RESET_SCORED,
    RESET_REWARD,
) = range(len(StepParams._fields))


@numba.njit(cache=True, nogil=True)
def _choose(q, rows, uniforms, next_uniform, playing, tilt, deltas, params, actions, commands, cum) -> None:
    """Every learner's soft-max action in its current cell (a playing learner uses up its uniform), and
    the command: the measured tilt plus the action's change."""
    q_init, tau = params[Q_INIT], params[TAU]
    for b in range(len(rows)):
        u = uniforms[next_uniform[b]]
        if playing[b]:
            next_uniform[b] += 1
        a = choose(q, rows[b], u, q_init, tau, cum)
        actions[b] = a
        commands[b, 0] = tilt[0, b] + deltas[a, 0]
        commands[b, 1] = tilt[1, b] + deltas[a, 1]


@numba.njit(cache=True, nogil=True)
def _learn(
    q,
    slots,
    keys,
    count,
    rows,
    gkeys,
    actions,
    playing,
    events,
    arc_end,
    arc,
    arc_before,
    motion,
    tilt,
    geom,
    offsets,
    params,
) -> int:
    """The Q update of every learner that played the step, creating the cells updated for the first
    time (in board order); each learner then stands in its new cell. Reward: cm along the path
    × 10 - 1 per step; the goal ends the look-ahead, and so does a hole if HOLE_ENDS is set (else
    it goes on from where the ball was put back). If RESET_SCORED is set a reset scores RESET_REWARD
    and ends the look-ahead where a hole does. `params`: `StepParams.array()`. The learners updated."""
    per_m, step_reward, hole_reward = params[PER_M], params[STEP_REWARD], params[HOLE_REWARD]
    goal_reward, gamma, alpha = params[GOAL_REWARD], params[GAMMA], params[ALPHA]
    scored_reset = params[RESET_SCORED] != 0.0
    hole_ends = params[HOLE_ENDS] != 0.0
    ends = GOAL | HOLE if hole_ends else GOAL
    if scored_reset and hole_ends:
        ends |= RESET
    learned = 0
    for b in range(len(rows)):
        nk = cell_key(motion[0, b], motion[1, b], motion[2, b], motion[3, b], tilt[0, b], tilt[1, b], geom) + offsets[b]
        nr = find(slots, keys, nk)
        if playing[b]:
            ev = events[b]
            reward = (arc_end[b] - arc_before[b]) * per_m + step_reward
            terminal = (ev & ends) != 0
            if ev & HOLE:
                reward = hole_reward
            elif ev & GOAL:
                reward = goal_reward
            elif scored_reset and ev & RESET:
                reward = params[RESET_REWARD]
            target = td_target(reward, reward + gamma * row_max(q, nr), terminal)
            row = rows[b]
            if row == 0:
                row = insert(slots, keys, count, gkeys[b])
                if nk == gkeys[b]:  # it stayed in the cell just created
                    nr = row
            update(q, row, actions[b], target, alpha)
            learned += 1
        rows[b] = nr
        gkeys[b] = nk
        arc_before[b] = arc[b]
    return learned


def play_curves(
    game: BatchedGame,
    cells: StateCells,
    table: QTable,
    cfg: DirectQConfig,
    runs: Sequence[LearnerRun],
    on_game: Callable[[int, GameRecord], None] | None = None,
    pause: Callable[[], bool] | None = None,
    stats: LockstepStats | None = None,
    max_batch_steps: int | None = None,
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
    params = StepParams.of(cfg).array()
    uniforms = np.zeros((n, UNIFORMS_PER_DRAW))
    uniforms_flat = uniforms.reshape(-1)  # a view: board b's uniform i is at b * UNIFORMS_PER_DRAW + i
    first_uniform = np.arange(n, dtype=np.intp) * UNIFORMS_PER_DRAW
    next_uniform = first_uniform.copy()  # where each board's next uniform is in uniforms_flat
    refill_in = 0  # steps before any board can have used its whole block (a board uses one per step)
    rngs: list[np.random.Generator | None] = [None] * n
    # Buffers kept across steps; the state is read in place from the simulator's storage.
    keys_of = CellKeys(cells, table.global_keys(np.zeros(n, dtype=np.int64)))
    geom, offsets = keys_of.geom, keys_of.offsets
    motion, tilt = game.sim.motion_rows, game.sim.tilt_rows
    gkeys = np.zeros(n, dtype=np.int64)
    rows = np.zeros(n, dtype=np.intp)
    actions = np.zeros(n, dtype=np.intp)
    commands = np.zeros((n, 2))
    cum = np.empty(N_ACTIONS)
    arc_before = np.zeros(n)
    room_steps = 256  # steps between reservations of room for the cells they may create
    reserve_in = 0
    index = table.index

    def start(ready: list[int]) -> None:
        game.start(ready)
        k = keys_of(motion, tilt)
        for b in ready:
            rngs[b] = runs[b].game_rng(len(runs[b].played))
            uniforms[b] = rngs[b].random(UNIFORMS_PER_DRAW)
            next_uniform[b] = first_uniform[b]
            gkeys[b] = k[b]
            rows[b] = index.get(int(gkeys[b]))
            arc_before[b] = game.arc[b]

    start([b for b in range(n) if len(runs[b].played) < runs[b].games])
    while game.n_playing and (max_batch_steps is None or stats.batch_steps < max_batch_steps):
        playing = game.playing
        if refill_in <= 0:
            used = next_uniform - first_uniform
            for b in np.flatnonzero(used >= UNIFORMS_PER_DRAW).tolist():
                uniforms[b] = rngs[b].random(UNIFORMS_PER_DRAW) if rngs[b] is not None else 0.0
                next_uniform[b] = first_uniform[b]
            refill_in = UNIFORMS_PER_DRAW - int((next_uniform - first_uniform).max())
        refill_in -= 1
        if reserve_in <= 0:
            table.reserve(room_steps * n)  # may replace the arrays: read them after
            reserve_in = room_steps
        reserve_in -= 1
        # (table.q is not kept in a variable: reserve can then grow it in place)
        _choose(table.q, rows, uniforms_flat, next_uniform, playing, tilt, deltas, params, actions, commands, cum)
        events = game.step(commands)
        stats.learn_steps += _learn(
            table.q,
            index.slots,
            index.keys,
            index.count,
            rows,
            gkeys,
            actions,
            playing,
            events,
            game.arc_end,
            game.arc,
            arc_before,
            motion,
            tilt,
            geom,
            offsets,
            params,
        )
        stats.batch_steps += 1
        if not game.eventful:  # games end only at an event (the goal, the clock cap)
            continue
        ended = playing & ~game.playing
        if ended.any():
            clock = game.clock()
            ready = []
            for b in np.flatnonzero(ended).tolist():
                rec = GameRecord(
                    time=round(float(clock[b]), 9),
                    completed=bool(events[b] & GOAL),
                    steps=int(game.steps[b]),
                    falls=int(game.hole_falls[b]),
                    resets=int(game.resets[b]),
                )
                runs[b].played.append(rec)
                rngs[b] = None
                if on_game is not None:
                    on_game(b, rec)
                if len(runs[b].played) < runs[b].games and not (pause is not None and pause()):
                    ready.append(b)
            start(ready)
    return stats
