"""The batched game plays the protocol of `Game`: the same commands give the same events, clock
and penalties on every board, whatever the other boards do."""

from __future__ import annotations

import numpy as np
import pytest

from labyrinth_core.sim.batched_game import CAPPED, GOAL, HOLE, RESET, BatchedGame, _ArcTable, _ForwardPoint, arc_length
from labyrinth_core.sim.game import Event, Game, GameRules, forward_point
from labyrinth_core.sim.maze import Maze, load_maze
from labyrinth_core.sim.physics import BoardState
from labyrinth_core.sim.progress import PathProgress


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
        assert (batched.hole_falls[b], batched.resets[b], batched.steps[b]) == (
            game.hole_falls,
            game.resets,
            game.steps,
        )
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


def test_a_stopped_board_waits_where_it_is(maze: Maze) -> None:
    batched = BatchedGame(maze, 2)
    batched.start([0, 1])
    for _ in range(20):
        batched.step(np.full((2, 2), 0.05))
    playing = batched.playing
    batched.stop([0])
    assert batched.playing is not playing and batched.playing.tolist() == [False, True] and batched.n_playing == 1
    tilt = batched.tilt[0].copy()
    for _ in range(30):
        assert batched.step(np.full((2, 2), -0.1))[0] == 0
    assert batched.steps.tolist() == [20, 50] and batched.tilt[0].tolist() == tilt.tolist()
    batched.start([0])
    assert batched.playing.all() and batched.steps[0] == 0


def test_the_goal_is_found_wherever_in_it_the_ball_is(maze: Maze) -> None:
    # The exact goal test runs only when a ball is in a cell flagged as near the goal: balls
    # scattered in and around the goal region must get GOAL exactly where they are inside it.
    n = 64
    batched = BatchedGame(maze, n, GameRules(max_game_seconds=60.0))
    batched.start(list(range(n)))
    rng = np.random.default_rng(5)
    (cx, cy), r = maze.goal.centre, maze.goal.radius
    angle, dist = rng.uniform(0, 2 * np.pi, n), r * rng.uniform(0.0, 1.6, n)
    batched.sim.reset(
        [BoardState(position=(cx + d * np.cos(a), cy + d * np.sin(a))) for a, d in zip(angle, dist)], list(range(n))
    )
    ev = batched.step(np.zeros((n, 2)))
    x, y = batched.sim.position.T
    inside = ((x - cx) ** 2 + (y - cy) ** 2 <= r**2) & (batched.sim.hole < 0)
    assert inside.any() and not inside.all()
    assert ((ev & GOAL) != 0).tolist() == inside.tolist()


@pytest.mark.parametrize("name", ["brio-medium", "slalom"])
def test_the_arc_lengths_are_path_progress_to_the_bit(name: str) -> None:
    maze = load_maze(name)
    progress = PathProgress(maze)
    table = _ArcTable(progress)
    rng = np.random.default_rng(6)
    w, h = maze.field_size
    xs, ys = rng.uniform(-0.02, w + 0.02, 5000), rng.uniform(-0.02, h + 0.02, 5000)
    xs[:100] = np.round(xs[:100], 3)  # on the grid's lines
    assert [arc_length(x, y, table.rows, table.geom) for x, y in zip(xs.tolist(), ys.tolist())] == [
        progress.arc_length(x, y) for x, y in zip(xs.tolist(), ys.tolist())
    ]


@pytest.mark.parametrize("name", ["brio-medium", "brio-hard", "slalom"])
def test_the_forward_point_is_game_forward_point_to_the_bit(name: str) -> None:
    maze = load_maze(name)
    progress = PathProgress(maze)
    forward = _ForwardPoint(maze, progress)
    rng = np.random.default_rng(7)
    arcs = np.concatenate([rng.uniform(-0.01, progress.length + 0.02, 400), progress._s0, [progress.length]])
    assert [forward.point_at(s) for s in arcs.tolist()] == [progress.point_at(s) for s in arcs.tolist()]
    assert [forward(s) for s in arcs.tolist()] == [forward_point(maze, progress, s) for s in arcs.tolist()]
