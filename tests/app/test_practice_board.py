"""The practice board: a stored game replayed in a loop at 1x, experiences coloured by practice's
scaling, and `PracticeBoard` on real sessions (a real database and hub, a headless viser server
standing in for the page)."""

from __future__ import annotations

import threading
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from app.practice.board import NO_GAME, PracticeBoard
from app.practice.trajectory import HOLD_SECONDS, GameLoop, TrajectoryError, scale_colours, scale_counts
from app.sessions import SessionHub
from labyrinth_core.sessions.runner import experience_scales
from labyrinth_core.sessions.store import SessionStore
from labyrinth_core.sim.maze import load_maze
from labyrinth_core.viz.scene import build_board_scene
from tests.app.practised_sessions import MAZE, played_sessions


def trajectory(n: int = 61, dt: float = 1 / 60) -> dict[str, np.ndarray]:
    t = np.arange(n) * dt + 5.0  # a game's clock need not start at 0
    return {
        "t": t.astype(np.float32),
        "x": np.linspace(0.01, 0.07, n, dtype=np.float32),
        "y": np.full(n, 0.1, np.float32),
        "tilt_x": np.linspace(0, 0.1, n, dtype=np.float32),
        "tilt_y": np.zeros(n, np.float32),
    }


# --- the replay loop and the colours -------------------------------------------------------------
def test_the_game_loops_at_1x_and_holds_its_end_before_starting_again():
    arrays = trajectory()
    loop = GameLoop(arrays)
    assert loop.duration == pytest.approx(1.0) and loop.period == pytest.approx(1.0 + HOLD_SECONDS)
    t0 = 100.0
    assert loop.index(t0) == 0  # the first call starts the clock
    assert loop.at(t0) == ((0.0, 0.0), (pytest.approx(0.01), pytest.approx(0.1)))
    assert loop.index(t0 + 0.5 + 1e-6) == 30  # half a second in: step 30 of 60
    tilt, ball = loop.at(t0 + 0.5 + 1e-6)
    assert tilt[0] == pytest.approx(arrays["tilt_x"][30]) and ball[0] == pytest.approx(arrays["x"][30])
    assert loop.index(t0 + 1.0 + 0.5 * HOLD_SECONDS) == 60  # the end is held ...
    assert loop.index(t0 + loop.period + 1e-6) == 0  # ... then it starts again
    assert loop.index(t0 + 3 * loop.period + 0.25 + 1e-6) == 15


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"tilt_y": None}, "the stored game has no tilt_y"),
        ({"x": np.zeros(3, np.float32)}, "empty or of different lengths"),
        (
            {
                "t": np.zeros(0, np.float32),
                "x": np.zeros(0),
                "y": np.zeros(0),
                "tilt_x": np.zeros(0),
                "tilt_y": np.zeros(0),
            },
            "empty",
        ),
        ({"y": np.full(61, np.nan, np.float32)}, "not finite"),
        ({"t": np.arange(61, 0, -1).astype(np.float32)}, "times go backwards"),
    ],
)
def test_a_stored_game_that_cannot_be_replayed_is_refused_in_one_line(change, message):
    arrays = {**trajectory(), **change}
    arrays = {k: v for k, v in arrays.items() if v is not None}
    with pytest.raises(TrajectoryError, match=message):
        GameLoop(arrays)


def test_experiences_are_green_when_brought_nearer_grey_unchanged_red_when_pushed_farther():
    colours = scale_colours(np.array([1.0, 0.5, 0.25, 2.0, 8.0, np.sqrt(2.0)]))
    grey, green, red = tuple(colours[0]), tuple(colours[1]), tuple(colours[3])
    assert grey == (150, 150, 150) and green == (47, 158, 68) and red == (224, 49, 49)
    assert tuple(colours[2]) == green and tuple(colours[4]) == red  # saturated beyond a factor of 2
    half_way = (np.array(grey, int) + np.array(red, int)) / 2
    assert np.all(np.abs(colours[5].astype(int) - half_way) <= 0.5 + 1e-9)
    assert colours.dtype == np.uint8 and colours.shape == (6, 3)
    assert scale_counts(np.array([1.0, 0.9, 1.2, 1.5, 1.0 + 1e-6])) == (1, 2, 2)


# --- the board on real sessions ------------------------------------------------------------------
@pytest.fixture(scope="module")
def sessions(tmp_path_factory):
    return played_sessions(tmp_path_factory.mktemp("board-sessions") / "sessions.sqlite")


class StandInView:
    """The tab's board as the practice board uses it: the scene's board, and what was drawn on it."""

    def __init__(self, scene: Any, maze) -> None:
        self.board = build_board_scene(scene, maze, path=False)
        self.shown: list[tuple] = []

    def show(self, tilt, ball) -> None:
        self.shown.append((tilt, ball))


class StandInTab:
    """What `PracticeBoard` reads of its tab (the real one needs a browser's client)."""

    def __init__(self, server: Any, hub: SessionHub, maze_name: str = MAZE) -> None:
        self.client = SimpleNamespace(gui=server.gui, scene=server.scene, client_id=0)
        self.sessions = hub
        self.maze = load_maze(maze_name)
        self.view = StandInView(server.scene, self.maze)
        self.board_note = server.gui.add_markdown("")  # the Practice panel's note, which the legend follows
        self.closed = False
        self.taken: list[Any] = []

    def take_board(self, feature: Any) -> None:
        self.taken.append(feature)


@pytest.fixture
def hub(sessions):
    return SessionHub(sessions.db)  # not started: the board reads the database itself


def wait_for_workers(board: PracticeBoard) -> None:
    for worker in list(board._workers):
        worker.join(30)
        assert not worker.is_alive()


def nodes(server) -> set[str]:
    return set(server.scene._handle_from_node_name)


def test_a_session_without_a_finished_game_or_on_another_maze_is_not_shown(server, hub, sessions):
    tab = StandInTab(server, hub)
    board = PracticeBoard(tab, tab.board_note.order)
    assert not board.show(sessions.waiting) and board.message == NO_GAME
    assert not board.show(sessions.elsewhere) and board.message == NO_GAME  # no game there either
    assert not board.show(999) and "no session 999" in board.message
    assert not board.active and tab.taken == [] and not board.frame(0.0, None)
    other = StandInTab(server, hub, maze_name="brio-medium")
    board = PracticeBoard(other, other.board_note.order)
    assert not board.show(sessions.primitive)
    assert board.message.startswith(
        f"session {sessions.primitive} practised on the maze {MAZE}; the board shows brio-medium"
    )


def test_the_last_game_is_replayed_with_the_experiences_coloured_by_practice(server, hub, sessions):
    tab = StandInTab(server, hub)
    board = PracticeBoard(tab, tab.board_note.order)
    with SessionStore(sessions.db) as store:
        game, arrays = store.last_game(sessions.primitive)
        positions, factors = experience_scales(store, sessions.primitive)
    assert board.show(sessions.primitive) and board.active and board.message is None
    assert tab.taken == [board] and board.game == game == 1
    # the replay: the stored game, step by step on the wall clock, drawn by the tab's loop
    assert board.frame(10.0, None) and board.frame(10.5 + 1e-6, None)
    (tilt0, ball0), (tilt1, ball1) = tab.view.shown
    assert ball0 == pytest.approx((arrays["x"][0], arrays["y"][0]))
    assert tilt0 == pytest.approx((arrays["tilt_x"][0], arrays["tilt_y"][0]))
    assert ball1 == pytest.approx((arrays["x"][30], arrays["y"][30]))
    assert tilt1 == pytest.approx((arrays["tilt_x"][30], arrays["tilt_y"][30]))
    # the colours arrive from their own thread, one dot per experience
    wait_for_workers(board)
    assert board.points is not None and board.points.name in nodes(server)
    np.testing.assert_allclose(board.points.points[:, :2], positions, atol=1e-6)
    np.testing.assert_array_equal(board.points.colors, scale_colours(factors))
    nearer, same, farther = scale_counts(factors)
    assert nearer + farther > 0  # two practice games moved some experiences
    assert board.legend.visible and f"({nearer} nearer, {same} unchanged, {farther} farther)" in board.legend.content
    assert f"session {sessions.primitive}'s game 2, its last finished, replayed at 1×" in board.legend.content
    assert board.legend.order == pytest.approx(tab.board_note.order + 0.5)  # just below the note
    # shown again (a newer game): the colours of the same checkpoint are not worked out again
    workers = list(board._workers)
    assert board.show(sessions.primitive) and board._workers == workers and board.points is not None
    # another feature takes the board: the replay and its dots go
    name = board.points.name
    board.release()
    assert not board.active and board.points is None and name not in nodes(server) and not board.legend.visible
    assert not board.frame(11.0, None)


def test_a_direct_session_is_replayed_without_experiences(server, hub, sessions):
    tab = StandInTab(server, hub)
    board = PracticeBoard(tab, tab.board_note.order)
    assert board.show(sessions.direct)
    assert board._workers == [] and board.points is None
    assert "keeps no experiences to colour" in board.legend.content
    assert board.frame(0.0, None) and len(tab.view.shown) == 1


def test_colours_that_arrive_after_the_board_was_let_go_are_dropped(server, hub, sessions):
    tab = StandInTab(server, hub)
    board = PracticeBoard(tab, tab.board_note.order)
    started = threading.Event()
    real = board._work_out_scales

    def slow(key, generation):
        started.set()
        board.lock.acquire()  # held until the test lets go of the board
        board.lock.release()
        real(key, generation)

    board._work_out_scales = slow
    with board.lock:
        assert board.show(sessions.primitive)
        assert started.wait(10)
        board.release()
    wait_for_workers(board)
    assert board.points is None and not any(n.endswith("practice_experiences") for n in nodes(server))
    board.close()
    assert not board.active
