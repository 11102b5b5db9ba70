"""DIRECT after observation: recorded games run through the Q update as if the learner had played them.

A recorded game gives one transition per control step: the state before the step (the start,
the state after the previous step, or, after a hole or a reset, where the protocol put the ball),
the nearest of the 9 actions to the tilt change the player made, the reward the learner would
have had, and the state after (the next transition's state before).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numba
import numpy as np

from ...demos.gamefile import GameFile
from ...sim.game import Event, GameRules, forward_point
from ...sim.maze import Maze
from ...sim.progress import PathProgress
from .cellindex import find, insert
from .cells import StateCells
from .config import DirectQConfig
from .table import QTable, nearest_actions, row_max, td_target, update


@dataclass(frozen=True)
class Transitions:
    """One recorded game's transitions: cell keys before and after, actions, rewards, ends of look-ahead."""

    keys: np.ndarray  # (N,)
    actions: np.ndarray  # (N,)
    rewards: np.ndarray  # (N,)
    next_keys: np.ndarray  # (N,)
    terminal: np.ndarray  # (N,) bool: the goal, and a hole if the config ends the look-ahead there


def game_transitions(
    game: GameFile,
    maze: Maze,
    cells: StateCells,
    cfg: DirectQConfig,
    progress: PathProgress,
    rules: GameRules | None = None,
) -> Transitions:
    rules = rules or GameRules()
    n = game.steps
    post = np.concatenate((game.position.T, game.velocity.T, game.tilt.T))  # (6, N): after each step
    pre = np.empty_like(post)
    start = game.meta.start
    pre[:, 0] = [*start.position, *start.velocity, *start.tilt]
    pre[:, 1:] = post[:, :-1]
    events = game.events.astype(np.int64)
    arc_post = progress.arc_length_many(game.position)
    arc_pre = np.empty(n)
    arc_pre[0] = progress.arc_length(*start.position)
    arc_pre[1:] = arc_post[:-1]
    # Where the protocol put the ball after a failure: replay its progress bookkeeping.
    best = arc_pre[0]
    for k in range(n - 1):
        s = arc_post[k]
        if s >= best + rules.progress_step:
            best = s
        ev = events[k]
        if ev & (Event.HOLE | Event.RESET):
            failed_at = max(s, best) if ev & Event.RESET else s
            p = forward_point(maze, progress, failed_at + rules.advance_after_failure)
            pre[:, k + 1] = [p[0], p[1], 0.0, 0.0, 0.0, 0.0]
            arc_pre[k + 1] = progress.arc_length(*p)
            best = max(best, arc_pre[k + 1])
    rewards = (arc_post - arc_pre) * (cfg.reward_per_cm * 100.0) + cfg.step_reward
    hole = (events & Event.HOLE) != 0
    goal = (events & Event.GOAL) != 0
    rewards[hole] = cfg.hole_reward
    rewards[goal] = cfg.goal_reward
    scored_reset = np.zeros_like(hole)
    if cfg.reset_reward is not None:  # a reset scored as the config says, and ended where a hole is
        scored_reset = ((events & Event.RESET) != 0) & ~hole & ~goal
        rewards[scored_reset] = cfg.reset_reward
    keys = cells.keys(pre)
    after = np.empty(n, dtype=np.int64)
    after[:-1] = keys[1:]
    after[-1] = cells.keys(post[:, -1:])[0]
    actions = nearest_actions(game.tilt - pre[4:6].T, cfg.tilt_step)
    return Transitions(keys, actions, rewards, after, ((hole | scored_reset) & cfg.hole_ends_lookahead) | goal)


@numba.njit(cache=True, nogil=True)
def _pretrain(q, slots, keys, count, base, tkeys, actions, rewards, next_keys, terminal, passes, alpha, gamma) -> None:
    """`passes` passes of the Q update over the transitions in order, creating each cell at its first
    update (the learner's keys are `base` + cell key); the room for the cells must be reserved."""
    for _ in range(passes):
        for i in range(len(tkeys)):
            key = base + tkeys[i]
            row = find(slots, keys, key)
            if row == 0:
                row = insert(slots, keys, count, key)
            r = rewards[i]
            target = td_target(r, r + gamma * row_max(q, find(slots, keys, base + next_keys[i])), terminal[i])
            update(q, row, actions[i], target, alpha)


def pretrain(table: QTable, learner: int, games: Sequence[Transitions], passes: int) -> int:
    """Run the games' transitions through the Q update `passes` times, in order; the updates made."""
    if not games or passes == 0:
        return 0
    cat = [
        np.concatenate([getattr(t, f) for t in games]) for f in ("keys", "actions", "rewards", "next_keys", "terminal")
    ]
    tkeys, actions, rewards, next_keys, terminal = (
        np.ascontiguousarray(a, dtype=d) for a, d in zip(cat, (np.int64, np.intp, np.float64, np.int64, np.bool_))
    )
    table.reserve(len(tkeys))  # cells are created in the first pass only
    index = table.index
    _pretrain(
        table.q,
        index.slots,
        index.keys,
        index.count,
        learner * table.n_cells,
        tkeys,
        actions,
        rewards,
        next_keys,
        terminal,
        passes,
        table.cfg.alpha,
        table.cfg.gamma,
    )
    return passes * len(tkeys)
