"""The scripted teacher: its plan, determinism, a clean game on the default maze, its intent
labels, that it plays from observations alone, the `labyrinth teacher` command, and the
shipped database it generated."""

from __future__ import annotations

import ast
import inspect
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from labyrinth_core.cli.main import main
from labyrinth_core.cli.teacher import TEACHER_EPOCH, game_seed
from labyrinth_core.demos import teacher as teacher_module
from labyrinth_core.demos.gamefile import load_game
from labyrinth_core.demos.store import DemoStore, default_demos_dir
from labyrinth_core.demos.teacher import LABELS, Teacher, plan_legs
from labyrinth_core.sim.game import Game, run_game
from labyrinth_core.sim.geometry import point_segment_distance
from labyrinth_core.sim.maze import DEFAULT_MAZE
from tests.helpers import MEDIUM


def play(seed: int, teacher: Teacher | None = None) -> tuple[Game, Teacher]:
    teacher = teacher or Teacher(MEDIUM)
    return run_game(MEDIUM, teacher, seed=seed), teacher


def test_plan_follows_the_path_using_walls_and_corners():
    legs = plan_legs(MEDIUM)
    assert len(legs) >= len(MEDIUM.path) - 2
    assert legs[0].start == tuple(MEDIUM.start) and legs[-1].end == tuple(MEDIUM.goal.centre)
    for a, b in zip(legs, legs[1:]):
        assert a.end == b.start  # one continuous route
    assert sum(leg.wall_side != 0 for leg in legs) >= 8
    assert sum(leg.corner for leg in legs) >= 4
    assert any(leg.wall_ends_early for leg in legs)
    assert min(leg.hole_clearance for leg in legs) >= 0.004  # every leg's line passes clear of holes


def test_same_seed_same_game_other_seed_other_game():
    a, ta = play(11)
    b, tb = play(11, Teacher(MEDIUM))  # a fresh teacher: nothing carries over but the seed
    c, _ = play(12)
    for key, value in a.recording.arrays().items():
        np.testing.assert_array_equal(value, b.recording.arrays()[key])
    assert ta.labels == tb.labels and ta.style == tb.style
    assert not np.array_equal(a.recording.arrays()["position"], c.recording.arrays()["position"])
    # Re-using one teacher object for several games does not change them either.
    again, _ = play(11, tb)
    np.testing.assert_array_equal(again.recording.arrays()["command"], a.recording.arrays()["command"])


def test_a_teacher_game_completes_the_default_maze_cleanly():
    game, teacher = play(game_seed(0, 0))
    r = game.result()
    assert r.completed and r.hole_falls == 0 and r.resets == 0
    assert 20.0 <= r.time <= 26.0  # the paper's human database: 20-26 s
    assert len(teacher.labels) == r.steps


def test_intent_labels_cover_the_game_with_the_five_labels():
    game, teacher = play(game_seed(0, 1))
    spans = teacher.intent_spans()
    assert spans[0][0] == 0 and spans[-1][1] == game.result().steps
    for (a0, a1, la), (b0, b1, lb) in zip(spans, spans[1:]):
        assert a1 == b0 and la != lb  # contiguous, run-length
    assert all(b - a >= 3 for a, b, _ in spans)  # no one-frame flicker
    assert {label for _, _, label in spans} == set(LABELS)
    # Walls and corners, not only free guiding: a good part of the game is on walls.
    on_walls = sum(b - a for a, b, label in spans if label != "guide")
    assert on_walls > 0.4 * game.result().steps


def test_wall_roll_and_corner_intents_match_what_the_ball_does():
    """The labels are ground truth for a segmenter: when the teacher means to roll along a wall
    or sit in a corner, the ball is (mostly) there: within 1 mm of one wall, or of two."""
    walls = MEDIUM.all_walls
    a = np.array([w.a for w in walls])
    b = np.array([w.b for w in walls])
    reach = np.array([w.thickness / 2 for w in walls]) + MEDIUM.ball_radius + 0.001
    teacher = Teacher(MEDIUM)
    game = Game(MEDIUM)
    obs = game.reset()
    teacher.reset(game_seed(0, 2))
    near = {"wall_roll": [], "settle": [], "guide": []}
    while not game.done:
        game.step(*teacher.act(obs))
        obs = game.observation()
        touching = int((point_segment_distance(np.array([obs.position]), a, b)[0] < reach).sum())
        label = "settle" if teacher._settling else teacher.labels[-1]
        if label in near:
            near[label].append(touching)
    assert np.mean(np.array(near["wall_roll"]) >= 1) > 0.75
    assert np.mean(np.array(near["settle"]) >= 2) > 0.5  # in a corner: two walls (after a bounce)
    assert np.mean(np.array(near["guide"]) >= 1) < 0.2


def test_the_teacher_plays_from_observations_alone():
    """Given bare objects holding only what a person sees, it plays the same game."""
    reference, _ = play(5)
    teacher = Teacher(MEDIUM)
    teacher.reset(5)
    game = Game(MEDIUM)
    obs = game.reset()
    commands = []
    while not game.done:
        bare = SimpleNamespace(
            position=tuple(obs.position), velocity=tuple(obs.velocity), tilt=tuple(obs.tilt), time=float(obs.time)
        )
        cmd = teacher.act(bare)
        commands.append(cmd)
        game.step(*cmd)
        obs = game.observation()
    np.testing.assert_array_equal(np.array(commands), reference.recording.arrays()["command"])
    # And its module does not import the simulator (physics, batched boards, contacts).
    tree = ast.parse(inspect.getsource(teacher_module))
    imported = {node.module for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)}
    imported |= {alias.name for node in ast.walk(tree) if isinstance(node, ast.Import) for alias in node.names}
    assert not {m for m in imported if m and ("physics" in m or "batched" in m or "pymunk" in m)}


def test_teacher_command_writes_reproducible_demos(tmp_path: Path, capsys):
    argv = ["teacher", "--maze", DEFAULT_MAZE, "--games", "2", "--seed", "3", "--demos-dir"]
    assert main([*argv, str(tmp_path / "a")]) == 0
    out = capsys.readouterr().out
    assert "played 2 games, kept 2" in out and "teacher-3-000 .. teacher-3-001" in out
    assert main([*argv, str(tmp_path / "b")]) == 0
    for name in ("teacher-3-000.npz", "teacher-3-001.npz"):
        first = (tmp_path / "a" / DEFAULT_MAZE / name).read_bytes()
        assert first == (tmp_path / "b" / DEFAULT_MAZE / name).read_bytes()  # byte-identical
    entries = DemoStore(tmp_path / "a").list(maze=DEFAULT_MAZE)
    assert [e.id for e in entries] == ["teacher-3-000", "teacher-3-001"]
    meta = entries[0].meta
    assert meta.player == f"teacher:{game_seed(3, 0)}" and meta.created == TEACHER_EPOCH.isoformat()
    assert {span.label for span in meta.intent} <= set(LABELS)


def test_teacher_command_reports_a_shortfall_and_bad_options(tmp_path: Path, capsys):
    root = tmp_path / "demos"
    assert main(["teacher", "--games", "3", "--max-attempts", "1", "--demos-dir", str(root)]) == 1
    assert "kept only 1 of the 3" in capsys.readouterr().err
    assert len(list((root / DEFAULT_MAZE).glob("*.npz"))) == 1
    assert main(["teacher", "--games", "0", "--demos-dir", str(root)]) == 2
    assert "--games must be at least 1" in capsys.readouterr().err
    assert main(["teacher", "--maze", "no-such-maze", "--demos-dir", str(root)]) == 2
    capsys.readouterr()
    a_file = tmp_path / "a-file"
    a_file.write_text("x")
    assert main(["teacher", "--games", "1", "--demos-dir", str(a_file)]) == 2
    err = capsys.readouterr().err
    assert "is a file, not a folder" in err and err.count("\n") == 1 and "teacher on" not in err  # before any play


@pytest.mark.skipif(not (default_demos_dir() / DEFAULT_MAZE).is_dir(), reason="no shipped database")
def test_the_shipped_database_meets_the_targets():
    paths = sorted((default_demos_dir() / DEFAULT_MAZE).glob("teacher-0-*.npz"))
    assert len(paths) == 50
    games = [load_game(p, MEDIUM) for p in paths]
    digests = {g.arrays["command"].tobytes() for g in games}
    assert len(digests) == 50  # no two games identical
    labels_seen = set()
    for g in games:
        r = g.meta.result
        assert r.completed and r.hole_falls == 0 and r.resets == 0
        assert 20.0 <= r.time <= 26.0
        labels = {span.label for span in g.meta.intent}
        assert {"wall_roll", "into_corner"} <= labels  # every game uses walls and corners
        labels_seen |= labels
    assert labels_seen == set(LABELS)
