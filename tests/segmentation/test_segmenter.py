"""Segmentation: each primitive performed by a scripted game is recognised (type, start, end,
subgoal), with and without camera noise; no wall primitive without wall contact; noise makes no
contacts in open space; the contact detector against the simulator's own contact reports."""

from __future__ import annotations

import numpy as np
import pytest

from labyrinth_core import BoardState, Game, GameRules
from labyrinth_core.policies import RandomPolicy
from labyrinth_core.segmentation import SegmenterConfig, observe_with_noise, segment_game
from labyrinth_core.segmentation.events import Track, detect_contacts
from labyrinth_core.segmentation.noise import estimate_noise, finite_difference_velocity, run_bounds
from labyrinth_core.segmentation.primitives import PrimitiveType as P
from labyrinth_core.segmentation.walls import WallSet
from labyrinth_core.sim.game import Event
from labyrinth_core.sim.maze import Maze
from tests.helpers import BOX, MEDIUM, ON_WALL, R

CFG = SegmenterConfig()
WALL_KINDS = {P.ROLL_TO_CORNER, P.CORNER, P.ROLL_OFF_WALL, P.ROLL_FROM_WALL}
NOISE = 0.0005


def play(start: tuple[float, float], script: list[tuple[int, tuple[float, float]]], maze: Maze = BOX):
    """Run a scripted game from `start` at rest: (steps, command) pairs. Returns the arrays and,
    per step, the walls the simulator says the ball touches (for checking only)."""
    game = Game(maze, rules=GameRules(max_game_seconds=120))
    game.reset(BoardState(position=start))
    truth = []
    for steps, cmd in script:
        for _ in range(steps):
            game.step(*cmd)
            truth.append(sorted(c.wall for c in game.sim.contacts()))
    return game.recording.arrays(), truth


def true_gap(arrays, maze: Maze = BOX) -> np.ndarray:
    _, gap, _ = WallSet.from_maze(maze).measure(arrays["position"])
    return gap.min(axis=1)


def kinds(seg) -> list[P]:
    return [P(i.kind) for i in seg.instances]


def observed(arrays, noise: float, seed: int = 7):
    return observe_with_noise(arrays, noise, seed) if noise else arrays


@pytest.fixture(scope="module")
def manoeuvres():
    return {
        "guide": play((0.10, 0.04), [(40, (-0.015, 0.0)), (40, (0.02, 0.008)), (30, (0.0, -0.01))]),
        # On the bottom frame, rolled left along it into the bottom-left corner.
        "roll_to_corner": play((0.10, R), [(75, (-0.05, -0.03))]),
        # From 1.7 cm away, diagonally into the bottom-left corner; then the board almost level.
        "corner": play((0.018, 0.018), [(25, (-0.04, -0.04)), (40, (-0.008, -0.008))]),
        # Along the top of the free-standing wall and off its right end.
        "roll_off_wall": play((0.12, ON_WALL), [(33, (0.04, -0.02))]),
        # Resting on the top of the wall, then tilted off it.
        "roll_from_wall": play((0.10, ON_WALL), [(20, (0.0, -0.02)), (25, (0.0, 0.04))]),
        # Rolled down onto the wall (a hit), then off it again.
        "hit": play((0.10, 0.11), [(30, (0.0, -0.04)), (30, (0.01, 0.05))]),
    }


@pytest.mark.parametrize("noise", [0.0, NOISE])
def test_guide_without_wall_contact(manoeuvres, noise):
    arrays, truth = manoeuvres["guide"]
    assert not any(truth) and true_gap(arrays).min() > 0.01  # the script never comes near a wall
    seg = segment_game(observed(arrays, noise), BOX)
    assert not seg.contacts
    assert not set(kinds(seg)) & WALL_KINDS
    assert kinds(seg) == [P.GUIDE] and seg.instances[0].start == 0 and seg.instances[0].end == seg.steps


@pytest.mark.parametrize("noise", [0.0, NOISE])
def test_roll_to_corner(manoeuvres, noise):
    arrays, truth = manoeuvres["roll_to_corner"]
    arrival = next(k for k, t in enumerate(truth) if len(t) >= 2)
    assert truth[0] and arrival > 40  # on the wall from the start; a long ride before the corner
    seg = segment_game(observed(arrays, noise), BOX)
    assert kinds(seg) == [P.ROLL_TO_CORNER]
    inst = seg.instances[0]
    assert inst.start == 0 and inst.end == seg.steps  # never levelled: it holds the ball to the end
    assert abs(inst.extra["arrival"] - arrival) <= (3 if not noise else 5)
    assert inst.extra["slide"] > 0.08
    np.testing.assert_allclose(inst.subgoal[:2], (R, R), atol=0.0015)  # the corner
    assert np.hypot(*inst.subgoal[2:4]) < 0.03
    assert {BOX_FRAME_BOTTOM, BOX_FRAME_LEFT} <= set(inst.walls)


BOX_FRAME_BOTTOM, BOX_FRAME_LEFT = len(BOX.walls) + 0, len(BOX.walls) + 2


@pytest.mark.parametrize("noise", [0.0, NOISE])
def test_corner(manoeuvres, noise):
    arrays, truth = manoeuvres["corner"]
    arrival = next(k for k, t in enumerate(truth) if len(t) >= 2)
    assert not any(truth[:arrival])  # free flight into the corner
    seg = segment_game(observed(arrays, noise), BOX)
    assert kinds(seg) == [P.CORNER]
    inst = seg.instances[0]
    assert inst.start == 0 and inst.end == seg.steps
    assert abs(inst.extra["arrival"] - arrival) <= (3 if not noise else 5)
    np.testing.assert_allclose(inst.subgoal[:2], (R, R), atol=0.0015)
    assert np.hypot(*inst.subgoal[4:6]) < CFG.level_tilt  # the board almost level
    assert set(inst.walls) == {BOX_FRAME_BOTTOM, BOX_FRAME_LEFT}


@pytest.mark.parametrize("noise", [0.0, NOISE])
def test_roll_off_wall(manoeuvres, noise):
    arrays, truth = manoeuvres["roll_off_wall"]
    last = max(k for k, t in enumerate(truth) if t)
    assert arrays["position"][last, 0] > 0.138  # it left the wall at its right end (x = 0.14)
    gap = true_gap(arrays)
    clear = last + 1 + int(np.flatnonzero(gap[last + 1 :] >= CFG.clear_gap)[0])
    seen = observed(arrays, noise)
    seg = segment_game(seen, BOX)
    assert kinds(seg)[0] is P.ROLL_OFF_WALL and set(kinds(seg)[1:]) <= {P.GUIDE}
    inst = seg.instances[0]
    assert inst.start == 0 and abs(inst.end - clear) <= (2 if not noise else 4)
    assert inst.walls == (0,)
    np.testing.assert_array_equal(inst.subgoal, _subgoal(seen, inst.end))


@pytest.mark.parametrize("noise", [0.0, NOISE])
def test_roll_from_wall(manoeuvres, noise):
    arrays, truth = manoeuvres["roll_from_wall"]
    last = max(k for k, t in enumerate(truth) if t)
    assert 0.07 < arrays["position"][last, 0] < 0.13  # it left the wall's side, far from its ends
    clear = last + 1 + int(np.flatnonzero(true_gap(arrays)[last + 1 :] >= CFG.clear_gap)[0])
    seen = observed(arrays, noise)
    seg = segment_game(seen, BOX)
    assert kinds(seg)[0] is P.ROLL_FROM_WALL and set(kinds(seg)[1:]) <= {P.GUIDE}
    inst = seg.instances[0]
    assert inst.start == 0 and abs(inst.end - clear) <= (2 if not noise else 4)
    np.testing.assert_array_equal(inst.subgoal, _subgoal(seen, inst.end))
    assert inst.normals and inst.normals[0][1] > 0.99  # the wall's top face points up


@pytest.mark.parametrize("noise", [0.0, NOISE])
def test_hit_then_off_is_guide_then_roll_from_wall(manoeuvres, noise):
    arrays, truth = manoeuvres["hit"]
    hit = next(k for k, t in enumerate(truth) if t)
    seen = observed(arrays, noise)
    seg = segment_game(seen, BOX)
    assert kinds(seg)[:2] == [P.GUIDE, P.ROLL_FROM_WALL]
    guide, rfw = seg.instances[:2]
    assert guide.start == 0 and guide.end == rfw.start and abs(rfw.start - hit) <= 2
    np.testing.assert_array_equal(guide.subgoal, _subgoal(seen, rfw.start))  # subgoal: where the next begins
    assert any(c.impact for c in seg.contacts)


def test_a_subgoal_at_a_wall_has_the_velocity_the_ball_arrived_with_not_the_rebound(manoeuvres):
    # The Guide ends where the ball strikes the wall and the Roll From Wall begins: that row's velocity is
    # already the wall's rebound. The subgoal keeps the velocity the Guide brought the ball in with (its own
    # last row), moving into the wall; 'next_start' keeps the rebound (the subgoal as it was first defined).
    arrays, _ = manoeuvres["hit"]
    guide, rfw = segment_game(arrays, BOX).instances[:2]
    hit = rfw.start
    assert guide.end == hit
    normal = np.asarray(rfw.normals[0])  # the struck wall's face, pointing back at the ball
    np.testing.assert_array_equal(guide.subgoal[:2], arrays["position"][hit])
    np.testing.assert_array_equal(guide.subgoal[2:4], arrays["velocity"][hit - 1])
    np.testing.assert_array_equal(guide.subgoal[4:], arrays["tilt"][hit])
    assert guide.subgoal[2:4] @ normal < 0  # into the wall
    rebound = segment_game(arrays, BOX, SegmenterConfig(subgoal_velocity="next_start")).instances[0]
    np.testing.assert_array_equal(rebound.subgoal, _state(arrays, hit))
    assert rebound.subgoal[2:4] @ normal > guide.subgoal[2:4] @ normal  # the wall took speed out of it


def _state(arrays, k: int) -> np.ndarray:
    return np.concatenate([arrays["position"][k], arrays["velocity"][k], arrays["tilt"][k]])


def _subgoal(arrays, end: int) -> np.ndarray:
    """The subgoal of an instance ending at row `end`: that row's position and tilt, and the velocity of the
    instance's own last row (SegmenterConfig.subgoal_velocity = 'arrival')."""
    state = _state(arrays, end)
    state[2:4] = arrays["velocity"][end - 1]
    return state


def test_instances_carry_what_the_learner_needs(manoeuvres):
    arrays, _ = manoeuvres["hit"]
    seg = segment_game(arrays, BOX, game_id="g1")
    for inst in seg.instances:
        n = inst.end - inst.start
        assert inst.states.shape == (n, 6) and inst.commands.shape == (n, 2) and inst.game_id == "g1"
        np.testing.assert_array_equal(inst.state, inst.states[0])
        np.testing.assert_array_equal(inst.commands, arrays["command"][inst.start : inst.end])
        assert len(inst.walls) == len(inst.normals)
    # Instances and gaps tile the game without overlapping.
    cover = np.zeros(seg.steps, int)
    for inst in seg.instances:
        cover[inst.start : inst.end] += 1
    for a, b in seg.gaps:
        cover[a:b] += 1
    assert (cover == 1).all()


def test_a_hole_fall_ends_an_instance_with_its_failure(manoeuvres):
    arrays, _ = play((0.14, 0.04), [(40, (0.04, 0.0)), (20, (0.0, 0.0))])
    fall = int(np.flatnonzero(arrays["events"] & int(Event.HOLE))[0])
    seg = segment_game(arrays, BOX)
    before = [i for i in seg.instances if i.start <= fall < i.end]
    assert len(before) == 1 and before[0].end == fall + 1 and before[0].extra["failed"] == "hole"
    np.testing.assert_array_equal(before[0].subgoal, _state(arrays, fall))  # where it failed, not where it was put
    assert all(not (i.start <= fall < i.end - 1) for i in seg.instances)  # nothing spans the move


@pytest.mark.parametrize("seed", range(12))
def test_noise_makes_no_contacts_in_open_space(seed):
    # At rest, and rolling past a wall 3 mm away (parallel to it), with camera noise.
    rest, _ = play((0.10, 0.04), [(90, (0.0, 0.0))])
    past, truth = play((0.07, ON_WALL + 0.003), [(50, (0.02, 0.0))])
    assert not any(truth) and true_gap(past).min() > 0.0028
    for arrays in (rest, past):
        seg = segment_game(observe_with_noise(arrays, NOISE, seed), BOX)
        assert not seg.contacts
        assert not set(kinds(seg)) & WALL_KINDS


def test_noise_model_and_its_estimate():
    arrays, _ = play((0.10, 0.04), [(60, (-0.03, 0.0)), (60, (0.03, 0.01))])
    noisy = observe_with_noise(arrays, NOISE, 3)
    err = noisy["position"] - arrays["position"]
    assert abs(err.std() - NOISE) < 0.1 * NOISE
    np.testing.assert_allclose(
        noisy["velocity"],
        finite_difference_velocity(noisy["position"], 1 / 60, arrays["events"]),
        rtol=1e-9,
        atol=1e-12,
    )
    for key in ("time", "command", "tilt", "events"):
        np.testing.assert_array_equal(noisy[key], arrays[key])
    assert abs(estimate_noise(noisy["position"], noisy["events"]) - NOISE) < 0.15 * NOISE
    assert estimate_noise(arrays["position"], arrays["events"]) < 5e-5
    again = observe_with_noise(arrays, NOISE, 3)
    np.testing.assert_array_equal(again["position"], noisy["position"])  # seeded


def test_runs_break_where_the_ball_was_moved():
    events = np.zeros(10, np.uint8)
    events[3] = int(Event.HOLE)
    events[6] = int(Event.RESET)
    assert run_bounds(events) == [(0, 4), (4, 7), (7, 10)]


@pytest.fixture(scope="module")
def random_games():
    maze = MEDIUM
    out = []
    for seed in (0, 1):
        game = Game(maze, rules=GameRules(max_game_seconds=1000))
        obs = game.reset()
        policy = RandomPolicy(step=0.01, seed=seed)
        policy.reset(seed)
        truth = np.zeros((900, len(maze.walls) + 4), bool)
        for k in range(900):
            game.step(*policy.act(obs))
            obs = game.observation()
            for c in game.sim.contacts():
                truth[k, c.wall] = True
        out.append((game.recording.arrays(), truth))
    return maze, out


@pytest.mark.parametrize("noise", [0.0, NOISE])
def test_detected_contacts_match_the_simulator(random_games, noise):
    """Per step and wall, against pymunk's contact reports (bounces of under 3 steps bridged:
    pymunk reports a touch only if it lasts to the end of a step)."""
    maze, games = random_games
    walls = WallSet.from_maze(maze)
    for arrays, truth in games:
        track = Track.from_arrays(observed(arrays, noise))
        found = detect_contacts(track, walls).mask
        bridged = truth.copy()
        for j in range(truth.shape[1]):
            on = np.flatnonzero(truth[:, j])
            for a, b in zip(on[:-1], on[1:]):
                if 1 < b - a <= 3:
                    bridged[a:b, j] = True
        assert truth.any(axis=1).mean() > 0.3  # a random walk spends much of its time on walls
        recall = (found & truth).sum() / truth.sum()
        precision = (found & bridged).sum() / found.sum()
        steps_agree = (found.any(axis=1) == bridged.any(axis=1)).mean()
        assert recall > 0.97 and precision > (0.88 if noise else 0.93) and steps_agree > (0.85 if noise else 0.92)


def test_all_five_types_in_one_scripted_tour():
    # Down onto the wall, along it and off its end, to the right frame and down it into the
    # bottom-right corner, the board almost level there, then out of the corner and away.
    arrays, _ = play(
        (0.10, 0.11),
        [(30, (0.0, -0.04)), (40, (0.04, -0.02)), (70, (0.04, -0.04)), (50, (0.006, -0.006)), (40, (-0.01, 0.05))],
    )
    assert not arrays["events"].any()
    seg = segment_game(arrays, BOX)
    assert kinds(seg) == [P.GUIDE, P.ROLL_OFF_WALL, P.GUIDE, P.ROLL_TO_CORNER, P.CORNER, P.ROLL_FROM_WALL, P.GUIDE]
    assert seg.coverage == 1.0
    corner = seg.instances[4]
    np.testing.assert_allclose(corner.subgoal[:2], (0.2 - R, R), atol=0.0015)


def test_the_last_ride_into_the_goal_is_a_primitive_however_short() -> None:
    """On rooms the teacher settles the ball in the corner by the goal and rolls it 1.7 cm down the wall into
    the goal: a ride shorter than min_slide. It is the game's last primitive (its subgoal the ball in the goal);
    a short ride that does not end the game in the goal stays a gap."""
    from labyrinth_core.demos.store import DemoStore
    from labyrinth_core.sim.maze import load_maze

    maze = load_maze("rooms")
    game = DemoStore().load("teacher-0-013", maze)
    seg = segment_game(game, maze)
    steps = len(game.arrays["time"])
    last, ride = seg.instances[-1], seg.pieces[-1]
    assert ride.kind == "ride" and ride.exit == "game_end" and ride.slide < SegmenterConfig().min_slide
    assert last.end == steps and last.kind in (P.ROLL_TO_CORNER, P.ROLL_OFF_WALL)
    assert last.extra.get("truncated") and seg.instances[-2].kind is P.CORNER
    assert np.hypot(*(np.asarray(last.subgoal[:2]) - maze.goal.centre)) <= maze.goal.radius
    # the same game, its goal event taken away (as if the tab was closed there): the short ride is a gap
    arrays = {k: np.array(v) for k, v in game.arrays.items()}
    arrays["events"][-1] &= ~np.uint8(int(Event.GOAL))
    cut = segment_game(arrays, maze)
    assert cut.instances[-1].end < steps


def test_a_corner_held_by_leaning_into_its_walls_lasts_until_the_board_pulls_the_ball_out() -> None:
    """corner_hold="into_walls": the teacher's lean into the corner after the ball settles (just over
    level_tilt) belongs to the Corner, not to the next primitive; the Corner ends after the last step at
    which the board held the ball in (level, or pulling it off none of its walls by level_tilt)."""
    from labyrinth_core.demos.store import DemoStore
    from labyrinth_core.sim.maze import load_maze

    maze = load_maze("brio-medium")
    store = DemoStore()
    level, hold = SegmenterConfig(corner_hold="level"), SegmenterConfig(corner_hold="into_walls")
    longer = 0
    for entry in store.list(maze.name)[:5]:
        game = store.load(entry.id, maze)
        tilt = np.asarray(game.arrays["tilt"], dtype=float)
        by_level = {i.extra["arrival"]: i for i in segment_game(game, maze, level).instances if i.kind is P.CORNER}
        by_hold = {i.extra["arrival"]: i for i in segment_game(game, maze, hold).instances if i.kind is P.CORNER}
        assert by_level.keys() == by_hold.keys()  # the same corners, found the same way
        for arrival, held in by_hold.items():
            before = by_level[arrival]
            assert held.start == before.start and held.end >= before.end
            if held.end > before.end:
                longer += 1
                off = tilt[held.end - 1] @ np.asarray(held.normals, dtype=float).T
                assert off.max() < hold.level_tilt < np.hypot(*tilt[held.end - 1])  # leaning in, not level
    assert longer >= 3
