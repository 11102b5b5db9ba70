"""Hostile files in a real browser (issue 10): nothing a file holds runs as script in the page, a
database with broken files, a FIFO and a link to /dev/zero leaves every tab working, a maze that
cannot be built leaves the tab on its maze, and a tab closed mid-game loses nothing saved.

Every bad input is made by the test in its own temporary folders.
"""

from __future__ import annotations

import json
import os
import urllib.request

import pytest

from app.play.session import Phase
from labyrinth_core.demos.gamefile import load_game
from labyrinth_core.sim.maze import MAX_WALLS, Maze
from tests.app.conftest import SMALL, copy_shipped, open_maze_json
from tests.hostile.bad_files import DEEP_JSON, make_fifo, write_game
from tools.browser import chromium_path, open_app, push, text_input, text_of, wait_for

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(chromium_path() is None, reason="needs Debian's chromium (apt-get install chromium)"),
]
# Runs if rendered as HTML: it renames the page and marks the body.
PAYLOAD = "<img src=x onerror=\"document.title='pwned';document.body.dataset.pwned='yes'\">"
# Elements that could carry script: their count must not change while hostile text is shown.
ACTIVE = "document.querySelectorAll('img, iframe, script, object, embed, svg image').length"


@pytest.fixture
def page_of(ctx, pages):
    """page_of(app): a page on the app and its Tab, closed after the test."""

    def open_page(app):
        page, tab = open_app(ctx, app, SMALL)
        pages(page)
        return page, tab

    return open_page


def pick_maze(page, label: str) -> None:
    page.get_by_role("combobox", name="Maze").click()
    page.get_by_role("option", name=label).click()


def page_state(page) -> tuple:
    """What injected markup would change: the title, the body's marks and the number of active elements."""
    return page.title(), page.evaluate("JSON.stringify(document.body.dataset)"), page.evaluate(ACTIVE)


def test_text_from_files_shows_literally_and_runs_no_script(page_of, make_app, folders):
    # a maze file with HTML as a field name (quoted by the "Maze not loaded" message) ...
    (folders["mazes"] / "field.json").write_text(json.dumps({**open_maze_json(), PAYLOAD: 1}))
    # ... a valid maze named in HTML (quoted by the Demonstrations panel: no store folder has that name) ...
    (folders["mazes"] / "named.json").write_text(json.dumps({**open_maze_json(), "name": PAYLOAD}))
    # ... and a game file named in HTML in the database (listed among the skipped files)
    copy_shipped(folders["demos"])
    (folders["demos"] / "brio-medium" / f"{PAYLOAD}.npz").write_bytes(b"not a game")
    app = make_app()
    page, tab = page_of(app)
    clean = page_state(page)
    page.get_by_role("tab", name="Demonstrations").click()
    wait_for(lambda: "Skipped 1 unreadable file" in text_of(page), 5, "the skipped file")
    wait_for(lambda: f"{PAYLOAD}.npz" in text_of(page), 5, "its name, shown literally")
    assert "2 demonstrations" in text_of(page) and page_state(page) == clean
    page.get_by_role("tab", name="Play").click()
    pick_maze(page, str(folders["mazes"] / "field.json"))
    wait_for(lambda: "Maze not loaded" in text_of(page), 5, "the maze message")
    assert f"{PAYLOAD}: unknown field" in text_of(page) and page_state(page) == clean
    pick_maze(page, str(folders["mazes"] / "named.json"))
    wait_for(lambda: tab.play.session.maze.name == PAYLOAD, 5, "the maze named in HTML")
    page.get_by_role("tab", name="Demonstrations").click()
    wait_for(lambda: f"maze name {PAYLOAD!r} cannot be a store folder" in text_of(page), 5, "the store's message")
    # a person's name typed into Save is quoted by its message too
    page.get_by_role("tab", name="Play").click()
    pick_maze(page, str(folders["mazes"] / "open.json"))
    wait_for(lambda: tab.play.session.maze.name == "test-open", 5, "the open board")
    push(page, tab, at=(0.14, 0.16), by=(0.06, 0.0))
    wait_for(lambda: tab.play.session.phase is Phase.FINISHED, 8, "the goal")
    text_input(page, "Player name").fill("<b>bold</b> *x* [y](z)")
    page.wait_for_timeout(300)
    page.get_by_role("button", name="Save demonstration").click()
    wait_for(lambda: "Not saved" in text_of(page), 5, "the name refused")
    assert "(not '(' ')' '*' '/' '<')" in text_of(page)  # the first five, shown as they are
    assert page_state(page) == clean and tab.alive


def test_a_database_with_broken_files_a_fifo_and_dev_zero_leaves_tabs_working(page_of, make_app, folders):
    folder = copy_shipped(folders["demos"]) / "brio-medium"
    arrays = load_game(folder / "teacher-0-000.npz").arrays
    write_game(folder / "deep.npz", arrays, DEEP_JSON)
    fifo = make_fifo(folder / "x.npz")
    (folder / "zero.npz").symlink_to("/dev/zero")
    app = make_app()
    try:
        page, tab = page_of(app)
        page.get_by_role("tab", name="Demonstrations").click()
        wait_for(lambda: "2 demonstrations" in text_of(page), 5, "the good games")
        text = text_of(page)
        assert "Skipped 3 unreadable files" in text
        assert "deep.npz" in text and "x.npz" in text and "FIFO" in text and "zero.npz" in text
        assert len(tab.segmentation.panel._ids) == 2
        assert set(tab.watch.panel._boxes) == {"teacher-0-000", "teacher-0-001"}
        page.get_by_role("button", name="Replay", exact=True).click()
        wait_for(lambda: tab.replay.playback is not None, 5, "a replay of a good game")
        # a second tab opens and works too
        page2, tab2 = page_of(app)
        page2.get_by_role("button", name="Start").click()
        wait_for(lambda: tab2.play.session.phase is Phase.RUNNING, 5, "a game in the second tab")
        assert tab.alive and tab2.alive
    finally:
        release(fifo)


def release(fifo) -> None:
    """Let go of a reader stuck on `fifo` (if the app ever opened it blocking), so a failure cannot hang the run."""
    try:
        os.close(os.open(fifo, os.O_WRONLY | os.O_NONBLOCK))
    except OSError:  # no reader: nothing is stuck
        pass


def test_a_maze_that_cannot_be_built_leaves_the_tab_on_its_maze(page_of, make_app, folders, monkeypatch):
    import app.board.view
    import app.play.session

    for name in ("no-game", "no-scene"):
        (folders["mazes"] / f"{name}.json").write_text(json.dumps({**open_maze_json(), "name": name}))
    walls = [{"a": [0.1, 0.1], "b": [0.1, 0.12]}] * (MAX_WALLS + 1)
    (folders["mazes"] / "walls.json").write_text(json.dumps({**open_maze_json(), "walls": walls}))
    real_progress, real_scene = app.play.session.shared_progress, app.board.view.build_board_scene

    def progress(maze: Maze):
        if maze.name == "no-game":
            raise MemoryError()
        return real_progress(maze)

    def scene(scene_api, maze: Maze, **kw):
        if maze.name == "no-scene":
            raise RuntimeError("the scene could not be made")
        return real_scene(scene_api, maze, **kw)

    monkeypatch.setattr(app.play.session, "shared_progress", progress)
    monkeypatch.setattr(app.board.view, "build_board_scene", scene)
    lab = make_app()
    page, tab = page_of(lab)
    push(page, tab, at=(0.17, 0.115), by=(0.02, 0.0))
    wait_for(lambda: tab.play.session.phase is Phase.RUNNING, 5, "a game on brio-medium")
    game = tab.play.session.game
    for label, words in (
        ("walls.json", "walls"),
        ("no-game.json", "MemoryError"),
        ("no-scene.json", "the scene could not be made"),
    ):
        pick_maze(page, str(folders["mazes"] / label))
        wait_for(lambda: "Maze not loaded" in text_of(page) and words in text_of(page), 5, f"the message for {label}")
        menu = page.get_by_role("combobox", name="Maze")
        wait_for(lambda: menu.input_value() == "brio-medium", 5, "the menu back on the maze in play")
        assert tab.maze_label == "brio-medium" and tab.play.session.maze.name == "brio-medium"
        assert tab.play.session.game is game and tab.view.board.maze.name == "brio-medium" and tab.alive
    push(page, tab, at=(0.17, 0.115), by=(-0.02, 0.0))
    assert tab.play.session.phase is Phase.RUNNING  # the game went on
    pick_maze(page, str(folders["mazes"] / "open.json"))
    wait_for(
        lambda: tab.play.session.maze.name == "test-open" and tab.view.board.maze.name == "test-open",
        5,
        "a good maze after the bad ones",
    )
    wait_for(lambda: "Maze not loaded" not in text_of(page), 5, "the message to go")


def test_a_tab_closed_mid_game_loses_nothing_saved(page_of, make_app, folders):
    lab = make_app(maze=str(folders["mazes"] / "open.json"))
    page_a, tab_a = page_of(lab)
    push(page_a, tab_a, at=(0.14, 0.16), by=(0.06, 0.0))
    wait_for(lambda: tab_a.play.session.phase is Phase.FINISHED, 8, "the goal")
    text_input(page_a, "Player name").fill("Ann")
    page_a.wait_for_timeout(300)
    page_a.get_by_role("button", name="Save demonstration").click()
    saved = wait_for(lambda: list(folders["demos"].rglob("*.npz")), 5, "the saved game")
    before = saved[0].read_bytes()
    page_b, tab_b = page_of(lab)
    push(page_b, tab_b, at=(0.14, 0.16), by=(-0.01, 0.0))
    wait_for(lambda: tab_b.play.session.phase is Phase.RUNNING, 5, "a game under way in tab B")
    page_b.close()
    wait_for(lambda: tab_b.client.client_id not in lab.tabs and not tab_b.alive, 5, "tab B to go away")
    assert list(folders["demos"].rglob("*.npz")) == saved and saved[0].read_bytes() == before
    assert load_game(saved[0]).meta.player == "human:Ann"
    with urllib.request.urlopen(lab.url, timeout=10) as resp:
        assert resp.status == 200
    page_c, tab_c = page_of(lab)
    page_c.get_by_role("tab", name="Demonstrations").click()
    wait_for(lambda: "Ann" in text_of(page_c), 5, "the saved game in a new tab")
    assert tab_a.alive and tab_c.alive and len(lab.tabs) == 2
