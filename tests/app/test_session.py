"""Fast tests of the app's logic without a browser: the tab's game, drag-to-tilt, replays, the library."""

from __future__ import annotations

import json
import threading

import numpy as np
import pytest

from app.board.tilt import DragTilt, on_plane
from app.mazes import MazeCatalog
from app.pacing import MAX_CATCH_UP_STEPS
from app.play.session import Phase, PlayerNameError, PlaySession, player_id
from app.recording import DemoLibrary
from app.replay.playback import Playback
from labyrinth_core.demos.gamefile import load_game
from labyrinth_core.demos.store import DemoStore
from labyrinth_core.errors import GameFileError, MazeError
from labyrinth_core.sim.game import GameRules
from labyrinth_core.sim.maze import Maze, load_maze
from tests.app.conftest import DT, open_maze_json


@pytest.fixture
def maze() -> Maze:
    """The open test board (this module's games need no walls)."""
    return Maze.model_validate(open_maze_json())


def play_to_goal(session: PlaySession, t0: float = 100.0) -> float:
    session.start(t0)
    session.set_command(0.1, 0.0)
    t = t0
    while session.phase is Phase.RUNNING:
        t += DT
        session.catch_up(t)
        assert t - t0 < 10, "the ball never reached the goal"
    return t


def play_left_alone(session: PlaySession, frames: int) -> list:
    """Start at clock 0 and run `frames` 60 Hz frames on a level board; the notices told."""
    session.start(0.0)
    notices = []
    for k in range(1, frames + 1):
        notices += session.catch_up(k * DT + 1e-6)
    return notices


# --- player names ------------------------------------------------------------------------
def test_player_names():
    assert player_id("  Ada   Lovelace ") == "human:Ada Lovelace"
    assert player_id("bob_2.0-x") == "human:bob_2.0-x"
    for bad, why in [
        ("", "enter a player name"),
        ("   ", "enter a player name"),
        ("../../etc/passwd", "not '/'"),
        ("a\\b", r"not '\\'"),
        ("x" * 10_000, "10,000 characters"),
        ("...", "at least one letter"),
        ("名前", "may use letters"),
    ]:
        with pytest.raises(PlayerNameError, match=why):
            player_id(bad)


# --- the game, paced by the clock ---------------------------------------------------------
def test_clock_paces_the_game_and_pause_stops_it(maze):
    s = PlaySession(maze)
    assert s.phase is Phase.READY and s.catch_up(5.0) == []
    assert s.snapshot().steps == 0  # nothing runs before Start
    s.start(10.0)
    s.catch_up(10.0 + 30 * DT + 1e-6)
    assert s.snapshot().steps == 6  # capped: a late first frame does not replay the stall at once
    for k in range(1, 31):
        s.catch_up(10.0 + 30 * DT + k * DT + 1e-6)
    assert s.snapshot().steps == 36
    assert s.pause() and s.phase is Phase.PAUSED
    s.catch_up(20.0)
    assert s.snapshot().steps == 36
    assert s.start(30.0) and s.phase is Phase.RUNNING  # resume: the paused time is not played
    s.catch_up(30.0 + 2 * DT + 1e-6)
    assert s.snapshot().steps == 38
    assert MAX_CATCH_UP_STEPS == 6


def test_latest_command_is_used_and_clamped(maze):
    s = PlaySession(maze)
    assert s.set_command(1.0, -1.0) == (s.max_tilt, -s.max_tilt)
    with pytest.raises(ValueError):
        s.set_command(float("nan"), 0.0)
    s.set_command(0.05, 0.0)
    s.start(0.0)
    s.catch_up(0.5)
    s.set_command(0.0, 0.02)
    s.advance(1)
    assert s.game.recording.command[-1] == (0.0, 0.02)
    assert s.game.recording.command[0] == (0.05, 0.0)
    s.level()
    assert s.command == (0.0, 0.0)


def test_goal_finishes_and_the_game_can_be_saved_then_a_fresh_one_starts(maze, tmp_path):
    s = PlaySession(maze)
    play_to_goal(s)
    assert s.phase is Phase.FINISHED
    res = s.result()
    assert res is not None and res.completed and res.hole_falls == 0
    lib = DemoLibrary(DemoStore(tmp_path))
    entry = lib.save(s.finished_game(), player_id("tester"))
    back = load_game(entry.path, maze)
    np.testing.assert_array_equal(back.position, np.array(s.game.recording.position))
    assert back.meta.result == res
    assert s.discard() and s.phase is Phase.READY and s.snapshot().steps == 0


def test_hole_fall_is_told_levels_the_board_and_counts(maze):
    s = PlaySession(maze)
    s.start(0.0)
    s.set_command(0.0, -0.14)  # towards the hole below the start
    notices, t = [], 0.0
    while not notices and t < 5:
        t += DT
        notices = s.catch_up(t)
    assert [n.kind for n in notices] == ["hole"]
    assert "+10 s" in notices[0].message
    hx, hy = maze.holes[0].centre
    assert np.hypot(notices[0].where[0] - hx, notices[0].where[1] - hy) < maze.holes[0].radius  # where it fell
    snap = s.snapshot()
    assert snap.hole_falls == 1 and snap.clock == pytest.approx(snap.play_time + 10)
    assert snap.command == (0.0, 0.0) and snap.tilt == (0.0, 0.0)
    assert snap.position[1] == pytest.approx(0.115)  # put back on the path


def test_given_up_game_finishes(maze):
    s = PlaySession(maze, rules=GameRules(max_game_seconds=0.5))
    notices = play_left_alone(s, frames=39)
    assert [n.kind for n in notices] == ["gave_up"] and s.phase is Phase.FINISHED
    assert s.result().completed is False


def test_reset_and_maze_switch_drop_the_game(maze):
    s = PlaySession(maze)
    s.start(0.0)
    s.catch_up(0.05)
    gen = s.generation
    s.reset()
    assert s.phase is Phase.READY and s.snapshot().steps == 0 and s.generation == gen + 1
    s.load_maze(load_maze("brio-easy"))
    assert s.maze.name == "brio-easy" and s.snapshot().position == tuple(s.maze.start)


def test_commands_from_other_threads_while_the_loop_runs(maze):
    """The GUI and drag handlers run in other threads: the session must stay consistent."""
    s = PlaySession(maze, rules=GameRules(max_game_seconds=1000))
    s.start(0.0)
    stop = threading.Event()

    def push() -> None:
        k = 0
        while not stop.is_set():
            s.set_command(-0.01 * (k % 5), 0.001 * (k % 3))  # towards the left wall: no goal, no hole
            k += 1

    th = threading.Thread(target=push)
    th.start()
    for k in range(1, 200):
        s.catch_up(k * DT + 1e-6)
    stop.set()
    th.join()
    rec = s.game.recording
    assert len(rec.command) == s.snapshot().steps == 199


# --- grab and push ------------------------------------------------------------------------
def test_drag_maps_board_offsets_to_tilt():
    camera = np.array([0.0, -0.3, 0.4])
    drag = DragTilt(max_tilt=0.14, gain=2.0)
    grab = np.array([0.0, 0.0, 0.0])
    drag.begin(grab, camera, (0.01, 0.0))
    # a point on viser's camera-facing drag plane, 3 cm to the right of the grab point
    assert drag.update(np.array([0.03, 0.0, 0.0]), camera) == pytest.approx((0.07, 0.0))
    # pushing away from the viewer tilts +y (the ball rolls away); measured on the board plane
    ray_point = on_plane(np.array([0.0, 0.02, 0.015]), camera, 0.0)
    t = drag.update(np.array([0.0, 0.02, 0.015]), camera)
    assert t[1] == pytest.approx(2.0 * ray_point[1]) and t[1] > 0
    assert drag.update(np.array([1.0, -1.0, 0.0]), camera) == (0.14, -0.14)  # clamped
    drag.rebase((0.0, 0.0))  # the board was levelled under the hand
    assert drag.update(np.array([0.05, 0.0, 0.0]), camera) == (0.0, 0.0)
    assert drag.update(np.array([0.06, 0.0, 0.0]), camera) == pytest.approx((0.02, 0.0))
    drag.end()
    with pytest.raises(RuntimeError):
        drag.update(grab, camera)


def test_on_plane_follows_the_line_of_sight():
    camera = np.array([0.0, -1.0, 1.0])
    # a point half-way along the sight line to (0.2, 0.0, 0.0)
    p = camera + 0.5 * (np.array([0.2, 0.0, 0.0]) - camera)
    assert on_plane(p, camera, 0.0) == pytest.approx([0.2, 0.0])
    level = np.array([0.1, 0.0, 1.0])  # a line of sight parallel to the plane
    assert on_plane(level, camera, 0.0) == pytest.approx([0.1, 0.0])


# --- replay -------------------------------------------------------------------------------
def test_playback_follows_the_recording(maze, tmp_path):
    s = PlaySession(maze)
    s.start(0.0)
    s.set_command(0.0, -0.14)
    t = 0.0
    while s.snapshot().hole_falls == 0:
        t += DT
        s.catch_up(t)
    s.set_command(0.1, 0.0)
    while s.phase is Phase.RUNNING:
        t += DT
        s.catch_up(t)
    entry = DemoLibrary(DemoStore(tmp_path)).save(s.finished_game(), "human:x")
    game = load_game(entry.path)
    pb = Playback(game)
    fr = pb.frame()
    assert fr.step == -1 and fr.position == tuple(maze.start)
    pb.play()
    pb.advance(0.5)
    k = round(0.5 * 60) - 1
    assert pb.frame().step == k and pb.frame().position == tuple(game.position[k])
    fall = int(game.steps_with(1)[0])
    pb.seek(float(game.time[fall]))
    fr = pb.frame()
    assert fr.hole_falls == 1 and fr.clock == pytest.approx(fr.time + 10)
    pb.set_speed(4.0)
    pb.advance(100.0)
    assert pb.head == pb.duration and not pb.playing and pb.frame().step == game.steps - 1
    pb.play()  # at the end, play starts again from the beginning
    assert pb.head == 0.0
    with pytest.raises(ValueError):
        pb.set_speed(0)


# --- the library and the maze menu --------------------------------------------------------
def test_library_notifies_lists_and_survives_a_deleted_file(maze, tmp_path):
    lib = DemoLibrary(DemoStore(tmp_path))
    heard: list[str] = []
    unsubscribe = lib.subscribe(heard.append)
    assert lib.entries(maze) == []
    games = []
    for name in ("a", "b"):
        s = PlaySession(maze)
        play_to_goal(s)
        games.append(lib.save(s.finished_game(), player_id(name)))
    assert heard == ["test-open", "test-open"]
    assert {e.id for e in lib.entries(maze)} == {g.id for g in games}
    games[0].path.unlink()  # deleted behind the app's back
    assert lib.poll() == ["test-open"] and len(heard) == 3
    assert [e.id for e in lib.entries(maze)] == [games[1].id]
    with pytest.raises(GameFileError, match="no demonstration"):
        lib.load(games[0].id, maze)
    with pytest.raises(GameFileError):
        lib.delete(games[0].id, maze.name)
    lib.delete(games[1].id, maze.name)
    assert lib.entries(maze) == [] and not games[1].path.exists()
    unsubscribe()
    lib.poll()
    n = len(heard)
    s = PlaySession(maze)
    play_to_goal(s)
    lib.save(s.finished_game(), "human:c")
    assert len(heard) == n


def test_two_tabs_saving_at_once_get_two_files(maze, tmp_path):
    lib = DemoLibrary(DemoStore(tmp_path))
    sessions = [PlaySession(maze) for _ in range(2)]
    for s in sessions:
        play_to_goal(s)
    barrier = threading.Barrier(2)
    out = []

    def save(s: PlaySession) -> None:
        barrier.wait()
        out.append(lib.save(s.finished_game(), "human:same"))  # same player, same second

    threads = [threading.Thread(target=save, args=(s,)) for s in sessions]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert len({e.path for e in out}) == 2 and all(e.path.exists() for e in out)


def test_maze_menu_lists_files_and_reports_bad_ones(tmp_path):
    (tmp_path / "good.json").write_text(json.dumps(open_maze_json()))
    bad = open_maze_json()
    bad["start"] = [0.5, 0.5]
    (tmp_path / "bad.json").write_text(json.dumps(bad))
    (tmp_path / "junk.json").write_text("{not json")
    cat = MazeCatalog(tmp_path)
    choices = cat.choices()
    assert choices[:3] == ["brio-easy", "brio-hard", "brio-medium"]
    assert str(tmp_path / "good.json") in choices and str(tmp_path / "bad.json") in choices
    assert cat.load(str(tmp_path / "good.json")).name == "test-open"
    with pytest.raises(MazeError, match="start .* outside the field"):
        cat.load(str(tmp_path / "bad.json"))
    with pytest.raises(MazeError, match="not valid JSON"):
        cat.load(str(tmp_path / "junk.json"))
    with pytest.raises(MazeError, match="no maze .* in the menu"):
        cat.load("/etc/passwd")
    with pytest.raises(MazeError, match="does not exist"):
        MazeCatalog(tmp_path / "nope")


def test_no_progress_reset_is_told(maze):
    s = PlaySession(maze, rules=GameRules(no_progress_seconds=0.5))
    notices = play_left_alone(s, frames=39)
    assert [n.kind for n in notices] == ["reset"] and "No progress for 0.5 s" in notices[0].message
    assert notices[0].where == tuple(maze.start) and s.snapshot().resets == 1
    assert s.snapshot().position[0] > maze.start[0]  # moved on along the path
