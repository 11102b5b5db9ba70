"""The game protocol: the paper's rules for hole falls, no progress, the goal and the cap."""

from __future__ import annotations

import math

import numpy as np
import pytest

from labyrinth_core.policies import ConstantPolicy, make_policy
from labyrinth_core.sim.game import Event, Game, GameRules, run_game
from labyrinth_core.sim.maze import Maze, load_maze
from labyrinth_core.sim.physics import BoardState
from labyrinth_core.sim.progress import PathProgress
from tests.helpers import CORRIDOR_HOLE, corridor


def play(game: Game, cmd: tuple[float, float], steps: int) -> list[Event]:
    return [game.step(*cmd) for _ in range(steps) if not game.done]


def test_a_fall_counts_moves_the_ball_forward_and_adds_the_penalty():
    maze = corridor()
    game = Game(maze)
    # Board already tilted so that the ball rolls straight at the hole.
    aim = (0.07, 0.03)
    game.reset(BoardState(position=maze.start, tilt=aim))
    events = []
    while not events or not events[-1] & Event.HOLE:
        events.append(game.step(*aim))
        assert len(events) < 300
    k = len(events) - 1
    assert all(e == Event(0) for e in events[:-1]) and events[-1] == Event.HOLE
    assert game.hole_falls == 1 and game.resets == 0
    assert game.clock == pytest.approx(game.play_time + 10.0)
    rec = game.recording.arrays()
    failed = rec["position"][k]
    assert math.dist(failed, CORRIDOR_HOLE) < 0.0075  # the recording shows where it fell
    assert rec["events"][k] == int(Event.HOLE)
    # Moved forward along the path, past the failure point, clear of the hole, at rest, board level.
    progress = game.progress
    x, y = game.sim.position
    assert progress.arc_length(x, y) >= progress.arc_length(*failed) + GameRules().advance_after_failure - 1e-9
    assert y == pytest.approx(0.1) and math.dist((x, y), CORRIDOR_HOLE) > 0.0075 + maze.ball_radius
    assert game.sim.velocity == (0.0, 0.0) and game.sim.tilt == (0.0, 0.0) and game.sim.hole == -1
    # Play goes on from there.
    assert game.step(0.0, 0.0) == Event(0)
    result = game.result()
    assert (result.hole_falls, result.penalties, result.completed) == (1, 1, False)
    assert result.time == pytest.approx(result.play_time + 10.0)


def test_no_progress_for_15_seconds_resets_with_a_penalty():
    maze = corridor()
    game = Game(maze)
    events = play(game, (0.0, 0.0), 900)  # a level board: the ball never moves
    assert events[:899] == [Event(0)] * 899 and events[899] == Event.RESET
    assert game.resets == 1 and game.hole_falls == 0
    assert game.play_time == pytest.approx(15.0) and game.clock == pytest.approx(25.0)
    assert game.progress.arc_length(*game.sim.position) == pytest.approx(GameRules().advance_after_failure)
    events = play(game, (0.0, 0.0), 900)
    assert events[-1] == Event.RESET and game.resets == 2
    assert game.progress.arc_length(*game.sim.position) == pytest.approx(2 * GameRules().advance_after_failure)


def test_progress_postpones_the_reset():
    game = Game(corridor(), GameRules(no_progress_seconds=1.0))
    game.reset(BoardState(position=(0.05, 0.1), tilt=(0.003, 0.0)))  # creeping forward
    events = play(game, (0.003, 0.0), 240)
    assert Event.RESET not in events and game.sim.position[0] > 0.1
    game.reset(BoardState(position=(0.05, 0.1)))  # at rest: reset after 1 s
    events = play(game, (0.0, 0.0), 240)
    assert events.index(Event.RESET) == 59


def test_reaching_the_goal_completes_the_game():
    maze = corridor()
    game = Game(maze)
    game.reset(BoardState(position=(0.2, 0.1)))
    events = play(game, (0.05, 0.0), 600)
    assert events[-1] == Event.GOAL and game.completed and game.done and not game.given_up
    assert math.dist(game.sim.position, maze.goal.centre) <= maze.goal.radius
    result = game.result()
    assert result.completed and result.penalties == 0 and result.time == pytest.approx(len(events) / 60)
    with pytest.raises(RuntimeError, match="over"):
        game.step(0.0, 0.0)


def test_the_cap_gives_the_game_up():
    game = Game(corridor(), GameRules(max_game_seconds=2.0))
    events = play(game, (0.0, 0.0), 1000)
    assert len(events) == 120 and game.done and game.given_up and not game.completed
    assert not game.result().completed


def test_penalties_count_towards_the_cap():
    game = Game(corridor(), GameRules(max_game_seconds=30.0))
    play(game, (0.0, 0.0), 10_000)
    assert game.resets == 1 and game.play_time == pytest.approx(20.0)  # 15 s + 10 s penalty + 5 s


def test_recording_follows_the_documented_convention():
    game = Game(corridor())
    cmds = [(0.01 * k, -0.005 * k) for k in range(30)]
    for c in cmds:
        game.step(*c)
    rec = game.recording.arrays()
    assert {k: v.shape for k, v in rec.items()} == {
        "time": (30,),
        "command": (30, 2),
        "tilt": (30, 2),
        "position": (30, 2),
        "velocity": (30, 2),
        "events": (30,),
    }
    assert np.allclose(rec["time"], (np.arange(30) + 1) / 60)
    assert np.array_equal(rec["command"], np.array(cmds))
    assert tuple(rec["position"][-1]) == game.sim.position and tuple(rec["tilt"][-1]) == game.sim.tilt
    obs = game.observation()
    assert obs.time == pytest.approx(0.5) and obs.position == game.sim.position
    assert np.array_equal(obs.as_array(), np.array([*obs.position, *obs.velocity, *obs.tilt]))


def test_bad_commands_are_refused():
    game = Game(corridor())
    for bad in (math.nan, math.inf):
        with pytest.raises(ValueError, match="finite"):
            game.step(bad, 0.0)
    assert game.steps == 0


def test_run_game_is_deterministic_per_seed():
    maze = load_maze()
    rules = GameRules(max_game_seconds=40.0)
    a = run_game(maze, make_policy("random"), seed=3, rules=rules)
    b = run_game(maze, make_policy("random"), seed=3, rules=rules)
    c = run_game(maze, make_policy("random"), seed=4, rules=rules)
    ra, rb = a.recording.arrays(), b.recording.arrays()
    assert all(np.array_equal(ra[k], rb[k]) for k in ra) and a.result() == b.result()
    assert not np.array_equal(ra["command"][:50], c.recording.arrays()["command"][:50])
    assert a.done


def test_run_game_with_a_constant_policy_on_the_default_maze():
    game = run_game(load_maze(), ConstantPolicy(0.0, 0.0), rules=GameRules(max_game_seconds=60.0))
    assert game.given_up and game.resets >= 2  # a level board: only the no-progress rule moves it on


def test_progress_never_projects_across_a_wall():
    maze = Maze.model_validate(
        {
            "name": "u-turn",
            "field_size": [0.3, 0.2],
            "walls": [{"a": [0.15, 0.0], "b": [0.15, 0.15]}],
            "path": [[0.03, 0.05], [0.03, 0.18], [0.2, 0.18], [0.2, 0.05]],
            "start": [0.03, 0.05],
            "goal": {"centre": [0.2, 0.05], "radius": 0.012},
        }
    )
    progress = PathProgress(maze)
    assert progress.length == pytest.approx(0.13 + 0.17 + 0.13)
    # Left of the wall, nearer to the last leg than to the first: it is still on the first leg.
    assert progress.arc_length(0.14, 0.05) == pytest.approx(0.0)
    assert progress.arc_length(0.16, 0.05) == pytest.approx(0.43)  # right of the wall: the last leg
    assert progress.to_go(0.16, 0.05) == pytest.approx(0.0, abs=1e-12)
    assert progress.arc_length(0.1, 0.18) == pytest.approx(0.13 + 0.07)
    assert progress.point_at(0.2) == pytest.approx((0.1, 0.18))
    pts = np.array([[0.14, 0.05], [0.16, 0.05], [0.1, 0.18], [0.5, -1.0]])
    assert progress.arc_length_many(pts).tolist() == [progress.arc_length(*p) for p in pts]
