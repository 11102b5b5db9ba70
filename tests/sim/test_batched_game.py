"""The batched game plays the protocol of `Game`: the same commands give the same events, clock
and penalties on every board, whatever the other boards do."""

from __future__ import annotations

import numpy as np

from labyrinth_core.sim.batched_game import CAPPED, GOAL, HOLE, RESET, BatchedGame
from labyrinth_core.sim.game import Event, Game, GameRules
from labyrinth_core.sim.maze import Maze


def _random_walk(rng: np.random.Generator, steps: int) -> np.ndarray:
    """Tilt commands that wander (and drop the ball into holes and stall it against walls)."""
    return np.clip(np.cumsum(rng.choice([-0.01, 0.0, 0.01], size=(steps, 2)), axis=0), -0.14, 0.14)


def test_each_board_plays_the_games_protocol(maze: Maze) -> None:
    rules = GameRules(max_game_seconds=60.0)
    rng = np.random.default_rng(3)
    steps = 60 * 60
    commands = np.stack([_random_walk(rng, steps) for _ in range(3)], axis=1)  # (steps, boards, 2)
    batched = BatchedGame(maze, 3, rules)
    batched.start([0, 1, 2])
    events, ended_at = [], {}
    for k in range(steps):
        ev = batched.step(commands[k])
        events.append(ev.copy())
        for b in np.flatnonzero(ev & (GOAL | CAPPED)).tolist():
            ended_at[b] = k
        if not batched.playing.any():
            break
    events = np.array(events)
    for b in range(3):
        game = Game(maze, rules, record=False)
        game.reset()
        seen = []
        while not game.done:
            seen.append(int(game.step(*commands[game.steps, b])))
        assert len(seen) == ended_at[b] + 1
        assert seen == (events[: len(seen), b] & (HOLE | RESET | GOAL)).tolist()
        assert (batched.hole_falls[b], batched.resets[b], batched.steps[b]) == (game.hole_falls, game.resets, game.steps)
        assert batched.clock()[b] == game.clock
    assert (events & HOLE).any() and (events & RESET).any()  # the walk exercised both failures
    assert int(Event.HOLE) == HOLE and int(Event.RESET) == RESET and int(Event.GOAL) == GOAL


def test_a_waiting_board_holds_still_and_has_no_events(maze: Maze) -> None:
    batched = BatchedGame(maze, 2, GameRules(max_game_seconds=1.0))
    batched.start([0, 1])
    for _ in range(61):
        batched.step(np.full((2, 2), 0.05))
    assert not batched.playing.any() and batched.steps.tolist() == [60, 60]
    batched.start([1])
    for _ in range(30):
        ev = batched.step(np.full((2, 2), 0.05))
        assert ev[0] == 0
    assert batched.steps.tolist() == [60, 30]
