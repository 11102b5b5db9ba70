"""The Practice tab without a browser: the learning curve's series, the status lines, and the
feature on a real hub and database (its service not started, so sessions stay where the test
puts them): bad input queues nothing, Start queues and opens a session, its curve grows with
only the new games, Compare overlays, Pause / Resume / Stop, and "against the baseline"."""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from app.play.session import Phase
from app.practice.curve import RUNNING_WINDOW, SessionCurve, curve_series, overlay
from app.practice.feature import PracticeFeature, baseline_config
from app.practice.panel import CHOSEN, ordinal, session_label, session_list, status_text
from app.presets import PRESET_HINT
from app.recording import DemoLibrary
from app.sessions import SessionHub
from labyrinth_core.demos.store import DemoStore
from labyrinth_core.experiments.compare import running_mean
from labyrinth_core.learning.presets import DEFAULT_PRESET, PRESETS, preset
from labyrinth_core.sessions.config import SessionConfig, session_config
from labyrinth_core.sessions.store import GameRow, SessionRow, SessionStore, UnreadableSession
from tests.app.conftest import REPO

MAZE = "spiral"


def game(i: int, t: float, falls: int = 0) -> GameRow:
    return GameRow(game=i, time=t, completed=True, hole_falls=falls, resets=0, primitives=3, wall_s=0.1)


def row(state: str, games_done: int = 0, games: int = 300, **kw: Any) -> SessionRow:
    return SessionRow(
        id=3,
        created="2026-01-01T00:00:00Z",
        config=session_config(maze=MAZE, games=games),
        state=state,
        demo_ids=["a"],
        games_done=games_done,
        **kw,
    )


# --- the curve ---------------------------------------------------------------------------------
def test_the_curve_grows_with_new_games_only_and_averages_like_the_experiments():
    curve = SessionCurve(1, teacher_mean=25.0)
    assert [len(a) for a in curve.data()] == [0] * 5
    times = [60.0, 50.0, 40.0, 45.0] + [30.0] * 20
    assert curve.append([game(i, t, falls=i % 2) for i, t in enumerate(times[:3])]) == 3
    assert curve.append([game(1, 50.0), game(2, 40.0), game(3, 45.0)]) == 1  # replayed games are skipped
    with pytest.raises(ValueError, match="game 9 arrived before game 4"):
        curve.append([game(9, 1.0)])
    curve.append([game(i, t) for i, t in enumerate(times) if i >= 4])
    x, t, avg, falls, teacher = curve.data()
    assert list(x) == list(range(1, 25)) and list(t) == times
    assert np.allclose(avg, running_mean(np.array(times), RUNNING_WINDOW))
    assert avg[0] == 60.0 and avg[-1] == pytest.approx(np.mean(times[-RUNNING_WINDOW:]))
    assert list(falls[:4]) == [0, 1, 0, 0] and np.all(teacher == 25.0)
    assert len(curve_series()) == len(curve.data())
    assert np.all(np.isnan(SessionCurve(2).data()[4]))  # no teacher games: no line


def test_the_overlay_puts_sessions_of_different_lengths_on_one_axis():
    a, b = SessionCurve(1), SessionCurve(2)
    a.append([game(i, 10.0 * (i + 1)) for i in range(4)])
    b.append([game(i, 5.0) for i in range(2)])
    x, ya, yb = overlay([a, b])
    assert list(x) == [1, 2, 3, 4]
    assert np.allclose(ya, [10, 15, 20, 25]) and list(yb[:2]) == [5, 5] and np.all(np.isnan(yb[2:]))
    assert [len(c) for c in overlay([])] == [0]


# --- the text ------------------------------------------------------------------------------------
def test_status_lines_say_where_a_session_stands():
    assert status_text(row("running", 11), None, 1) == "running: game 12 of 300"
    assert (
        status_text(row("running", 11, request="pause"), None, 1) == "running: game 12 of 300 (pausing after this game)"
    )
    assert status_text(row("queued"), 2, 1) == "queued: 2nd in line (1 session runs at a time)"
    assert status_text(row("queued"), 1, 3) == "queued: 1st in line (3 sessions run at a time)"
    assert status_text(row("paused", 12, reason="interrupted: the server stopped"), None, 1) == (
        "paused after 12 of 300 games (interrupted: the server stopped)"
    )
    assert status_text(row("failed", 7, reason="RuntimeError: boom"), None, 1).startswith(
        "failed: RuntimeError: boom (7 of 300 games kept"
    )
    assert status_text(row("done", 4, reason="stopped"), None, 1) == "stopped after 4 of 300 games"
    assert status_text(row("done", 300), None, 1) == "done: 300 of 300 games"
    assert [ordinal(n) for n in (1, 2, 3, 4, 11, 12, 13, 21, 22, 101)] == [
        "1st",
        "2nd",
        "3rd",
        "4th",
        "11th",
        "12th",
        "13th",
        "21st",
        "22nd",
        "101st",
    ]


def test_the_session_list_shows_file_text_literally():
    hostile = SessionRow(
        id=5,
        created="2026-01-01T00:00:00Z",
        state="failed",
        demo_ids=["a"],
        config=session_config(maze="/tmp/<img src=x onerror=alert(1)>.json"),
        reason="<script>alert(1)</script>",
    )
    text = session_list([hostile])
    assert "<img" not in text and "<script" not in text and "&lt;img" in text
    assert session_label(hostile).startswith("#5 · primitives · tables · <img")  # menus show plain text
    assert "No practice sessions yet" in session_list([])
    many = session_list([row("done", 1)] * 15)
    assert many.count("\n- ") == 12 and "and 3 older ones" in many
    bad = session_list([], unreadable=[UnreadableSession(4, "config: <b>not JSON</b>")])
    assert bad == "- *session 4 is unreadable: config: &lt;b&gt;not JSON&lt;/b&gt;*"


# --- the feature on a real database ----------------------------------------------------------
class Board:
    """The board's side of Practice, as far as the feature uses it: what it was asked to show."""

    def __init__(self) -> None:
        self.shown: list[int] = []
        self.active = False
        self.message: str | None = None
        self.has_game = False

    def show(self, sid: int) -> bool:
        self.shown.append(sid)
        self.active = self.has_game
        self.message = None if self.has_game else "no game finished yet"
        return self.has_game


class Play:
    def __init__(self) -> None:
        self.session = type("S", (), {"phase": Phase.READY})()


class PracticeTab:
    """A tab's parts that the Practice feature reads (its GUI is a real viser server's)."""

    def __init__(self, server: Any, hub: SessionHub, demos: Path, maze_label: str = MAZE) -> None:
        self.client = type("C", (), {"gui": server.gui})()
        self.sessions = hub
        self.library = DemoLibrary(DemoStore(demos))
        self.maze_label = maze_label
        self.practice_board = Board()
        self.play = Play()

    def board_holder(self) -> Any:
        return self.practice_board if self.practice_board.active else self.play


@pytest.fixture
def demos(tmp_path) -> Path:
    root = tmp_path / "demos"
    (root / MAZE).mkdir(parents=True)
    for i in range(3):
        shutil.copy(REPO / "demos" / MAZE / f"teacher-0-00{i}.npz", root / MAZE)
    return root


@pytest.fixture
def hub(tmp_path) -> SessionHub:
    hub = SessionHub(tmp_path / "sessions.sqlite")
    hub.poll()
    return hub


def make_feature(server, hub, demos, **kw) -> tuple[PracticeFeature, PracticeTab]:
    tab = PracticeTab(server, hub, demos, **kw)
    feature = PracticeFeature(tab)
    feature.update(0.0)
    return feature, tab


def test_bad_input_is_told_in_the_page_and_queues_nothing(server, hub, demos, tmp_path):
    feature, _ = make_feature(server, hub, demos)
    panel = feature.panel
    for fields, message in [
        ({"demos": None, "demo_ids": []}, "no demonstrations"),
        ({"learner": "dreaming"}, "learner"),
        ({"learner": "direct", "q": "lwpr"}, "q must be tables"),
        ({"demos": 9}, "9"),  # more than the 3 there are
        ({"demos": None, "demo_ids": ["teacher-0-042"]}, "teacher-0-042"),
    ]:
        feature.start({**panel.choice(), **fields})
        assert panel.message.visible and message in panel.message.content, (fields, panel.message.content)
    empty = tmp_path / "no-demos"
    nothing, _ = make_feature(server, hub, empty)
    nothing.start(nothing.panel.choice())
    assert "demonstration" in nothing.panel.message.content
    missing, _ = make_feature(server, hub, demos, maze_label=str(tmp_path / "nope.json"))
    missing.start(missing.panel.choice())
    assert "nope.json" in missing.panel.message.content
    panel.picker.mode.value = CHOSEN  # ticked, but none ticked
    feature.start(panel.choice())
    assert "no demonstrations" in panel.message.content
    assert SessionStore(hub.db_path).list() == []


def test_start_opens_the_session_and_its_curve_grows_as_games_finish(server, hub, demos):
    feature, tab = make_feature(server, hub, demos)
    other, _ = make_feature(server, hub, demos)  # a second tab of the same server
    panel = feature.panel
    panel.picker.k.value = "2"
    panel.games.value = "4"
    panel.seed.value = "7"
    feature.start(panel.choice())
    assert not panel.message.visible
    (sid,) = [r.id for r in hub.rows()]
    assert feature.selected == sid and tab.practice_board.shown == [sid]
    assert panel.board_note.visible and "no game finished yet" in panel.board_note.content
    assert panel.status.content == "**queued: 1st in line (1 session runs at a time)**"
    assert panel.pause_button.disabled is False and panel.resume_button.disabled is True
    row = hub.row(sid)
    assert row.config.maze == MAZE and row.config.seed == 7 and len(row.demo_ids) == 2 and row.config.games == 4
    assert panel.session.value == session_label(row)
    other.update(1.0)
    assert session_label(row) in other.panel.session.handle.options  # every tab lists it

    store = SessionStore(hub.db_path)  # the runner's side: a worker claims it and records games
    assert store.claim(sid, "worker:1")
    store.record_game(sid, game(0, 80.0, falls=3))
    hub.poll()
    feature.update(2.0)
    assert [len(a) for a in panel.curve.data] == [1] * 5 and panel.curve.data[1][0] == 80.0
    assert "running: game 2 of 4" in panel.status.content
    store.record_game(sid, game(1, 60.0))
    hub.poll()
    feature.update(2.1)  # too soon after the last redraw: waits
    assert len(panel.curve.data[0]) == 1
    feature.update(2.3)
    assert list(panel.curve.data[1]) == [80.0, 60.0] and list(panel.curve.data[3]) == [3.0, 0.0]
    assert feature.curve.games == 2
    # a finished game, and the board (idle, nobody playing) replays it
    tab.practice_board.has_game = True
    store.record_game(sid, game(2, 50.0))
    hub.poll()
    feature.update(3.0)
    # tried when opened and after each finished game (the board idle), shown at last
    assert tab.practice_board.shown == [sid] * 4 and not panel.board_note.visible
    tab.practice_board.active = False  # another feature took the board: the next game leaves it there
    store.record_game(sid, game(3, 45.0))
    hub.poll()
    feature.update(3.5)
    assert tab.practice_board.shown == [sid] * 4 and len(panel.curve.data[0]) == 4
    # pause: asked of the running session, it obeys after its game
    feature.pause()
    assert hub.row(sid).request == "pause" and "pausing after this game" in panel.status.content
    store.set_state(sid, "paused")
    hub.poll()
    feature.update(4.0)
    assert "paused after 4 of 4 games" in panel.status.content and not panel.resume_button.disabled
    feature.resume()
    assert hub.row(sid).state == "queued"
    feature.stop()
    assert hub.row(sid).state == "done" and hub.row(sid).reason == "stopped"
    feature.stop()  # a done session: told, nothing breaks
    assert "is done" in panel.message.content


def test_compare_overlays_and_the_baseline_reuses_maze_demonstrations_and_seed(server, hub, demos):
    feature, _ = make_feature(server, hub, demos)
    panel = feature.panel
    panel.picker.k.value = "2"
    panel.games.value = "3"
    panel.seed.value = "4"
    feature.start(panel.choice())
    first = feature.selected
    feature.against_baseline()
    base = feature.selected
    assert base != first
    a, b = hub.row(first), hub.row(base)
    assert b.config.learner == "direct" and b.config.q == "tables"
    assert b.demo_ids == a.demo_ids and b.config.seed == 4 and b.config.maze == MAZE and b.config.games == 3
    assert baseline_config(a).demo_ids == a.demo_ids
    store = SessionStore(hub.db_path)
    for sid, times in ((first, [40.0, 30.0, 20.0]), (base, [300.0, 250.0])):
        store.claim(sid, "worker:1")
        for i, t in enumerate(times):
            store.record_game(sid, game(i, t))
    hub.poll()
    feature.update(1.0)
    assert not panel.overlay.visible
    feature.compare([first, base])
    assert panel.overlay.visible and len(panel.overlay.series) == 3
    x, ya, yb = panel.overlay.data
    assert list(x) == [1, 2, 3] and np.allclose(ya, [40, 35, 30]) and np.allclose(yb[:2], [300, 275])
    store.record_game(base, game(2, 200.0))
    hub.poll()
    feature.update(2.0)
    assert np.allclose(panel.overlay.data[2], [300, 275, 250])  # the overlay grows too
    feature.compare([first])
    assert len(panel.overlay.series) == 2
    feature.compare([])
    assert not panel.overlay.visible
    # opening the older session from the menu shows its own curve
    feature.select(first)
    assert list(panel.curve.data[1]) == [40.0, 30.0, 20.0]
    feature.close()
    # a page opened later opens the newest session, without taking the board
    late, late_tab = make_feature(server, hub, demos)
    assert late.selected == base and len(late.panel.curve.data[0]) == 3 and late_tab.practice_board.shown == []


def test_a_damaged_game_row_is_named_in_the_page_and_the_other_sessions_still_show(server, hub, demos):
    import sqlite3

    feature, _ = make_feature(server, hub, demos)
    panel = feature.panel
    panel.picker.k.value = "2"
    feature.start(panel.choice())
    panel.seed.value = "1"
    feature.start(panel.choice())
    first, second = sorted(r.id for r in hub.rows())
    store = SessionStore(hub.db_path)
    store.record_game(second, game(0, 30.0))
    with sqlite3.connect(hub.db_path) as db:  # a hand-edited row: its time is text
        db.execute("UPDATE games SET time = 'NaN' WHERE session = ?", (second,))
    hub.poll()
    feature.select(second)  # no traceback: the page names the bad row, the status is the session's own
    assert f"session {second} in " in panel.message.content and "is unreadable: game 0: time" in panel.message.content
    assert panel.status.content.startswith("**queued") and len(panel.curve.data[0]) == 0
    feature.select(first)
    assert not panel.message.visible
    feature.update(10.0)  # the next redraw reads the bad session's list again, and keeps going
    assert {r.id for r in hub.rows()} == {first, second}


def test_the_same_settings_twice_are_refused_in_the_page(server, hub, demos):
    feature, _ = make_feature(server, hub, demos)
    feature.panel.picker.k.value = "2"
    feature.start(feature.panel.choice())
    feature.start(feature.panel.choice())  # a second quick click on Start
    assert "with the same settings is already queued" in feature.panel.message.content
    assert len(hub.rows()) == 1


@pytest.mark.parametrize(
    "box,typed,message",
    [
        ("games", "1e12", "Games must be a whole number from 1 to 100,000 (got '1e12')"),
        ("games", "100001", "Games must be from 1 to 100,000 (got 100,001)"),
        ("k", "999", "k must be from 1 to 50 (got 999)"),
        ("seed", "-3", "The seed must be a whole number"),
        ("seed", "7.5", "The seed must be a whole number"),
    ],
)
def test_a_number_out_of_range_or_mistyped_is_told_not_clamped(server, hub, demos, box, typed, message):
    feature, _ = make_feature(server, hub, demos)
    panel = feature.panel
    panel.picker.k.value = "2"
    handle = panel.picker.k if box == "k" else getattr(panel, box)
    handle.value = typed
    panel._start()
    assert panel.message.visible and message in panel.message.content, panel.message.content
    assert hub.rows() == []
    handle.value = "1,000" if box == "games" else "2"  # separators are fine
    panel._start()
    assert len(hub.rows()) == 1 and not panel.message.visible


def test_the_paper_preset_queues_a_session_with_the_papers_settings_and_labels_it(server, hub, demos):
    feature, _ = make_feature(server, hub, demos)
    panel = feature.panel
    assert panel.preset.options == PRESETS and panel.preset.value == DEFAULT_PRESET
    assert panel.preset.hint == PRESET_HINT and "paper: the paper's method, every departure" in PRESET_HINT
    panel.picker.k.value = "2"
    feature.start(panel.choice())
    panel.preset.value = "paper"
    feature.start(panel.choice())
    assert not panel.message.visible
    default, paper = sorted(hub.rows(), key=lambda r: r.id)
    chosen = preset("paper")
    assert paper.config.preset == "paper" and paper.config.demos == 2 and paper.config.maze == MAZE
    assert paper.config.observation == chosen.learner and paper.config.practice == chosen.practice
    # the default preset's session is the session it was before presets
    assert (
        default.config == SessionConfig(maze=MAZE, demos=2, demos_dir=str(demos)) and default.config.preset == "default"
    )
    assert session_label(paper) == f"#{paper.id} · primitives · tables · {MAZE} · seed 0 · paper preset"
    assert session_label(default) == f"#{default.id} · primitives · tables · {MAZE} · seed 0"
    assert panel.session.value == session_label(paper) and "paper preset" in panel.listing.content
    # under paper a ticked game must be one without a failure: the refusal says so
    feature.start({**panel.choice(), "demos": None, "demo_ids": ["teacher-0-042"]})
    assert "no failure-free completed demonstration 'teacher-0-042'" in panel.message.content
