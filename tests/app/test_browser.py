"""The web app in a real browser (Debian's chromium through playwright; `.ci/run` installs it).

Every test runs its own server on a free port with temporary demonstration and replay
folders, and closes its pages; the browser is shared by the module and closed at the end.
"""

from __future__ import annotations

import json
import time

import numpy as np
import pytest

from app.board.view import app_camera
from app.play.session import Phase
from labyrinth_core.demos.gamefile import GameMeta, load_game
from labyrinth_core.demos.store import DemoStore
from labyrinth_core.sim.game import Game
from labyrinth_core.sim.maze import Maze
from tests.app.conftest import SMALL, open_maze_json
from tools.browser import (
    chromium_path,
    close_notices,
    open_app,
    push,
    save_screenshot,
    screenshot_array,
    text_input,
    text_of,
    wait_for,
)

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(chromium_path() is None, reason="needs Debian's chromium (apt-get install chromium)"),
]


def board_region(img: np.ndarray) -> np.ndarray:
    return img[:, : img.shape[1] - 420]  # left of the GUI panel


def play_to_goal_by_dragging(page, tab) -> None:
    """On the open test board: push the marble into the hole below the start, then to the goal."""
    push(page, tab, at=(0.14, 0.16), by=(0.0, -0.05))
    wait_for(lambda: tab.play.session.snapshot().hole_falls >= 1, 8, "a fall into the hole")
    wait_for(lambda: "Fell into a hole: +10 s" in text_of(page), 5, "the fall told in the page")
    push(page, tab, at=(0.14, 0.16), by=(0.05, 0.0))
    wait_for(lambda: tab.play.session.phase is Phase.FINISHED, 8, "the goal")


# --- acceptance ---------------------------------------------------------------------------
def test_drag_tilts_the_board_and_the_ball_moves(ctx, make_app, pages, screenshots, capsys):
    app = make_app()
    page, tab = open_app(ctx, app)
    pages(page)
    assert tab.play.session.phase is Phase.READY
    before = tab.play.session.snapshot()
    shot0 = screenshot_array(page)
    w, h = tab.play.session.maze.field_size
    push(page, tab, at=(w * 0.6, h * 0.5), by=(0.03, 0.03), hold=0.8)  # towards the right and away
    snap = tab.play.session.snapshot()
    assert snap.phase is Phase.RUNNING  # grabbing the board started the game
    assert snap.command[0] > 0.03 and snap.command[1] > 0.03  # the tilt follows the push ...
    time.sleep(0.3)
    assert tab.play.session.snapshot().command == snap.command  # ... and stays where it was let go
    assert snap.tilt[0] > 0.03 and snap.tilt[1] > 0.03
    assert np.hypot(snap.position[0] - before.position[0], snap.position[1] - before.position[1]) > 0.002
    shot1 = screenshot_array(page)
    changed = np.count_nonzero(np.abs(board_region(shot1) - board_region(shot0)).sum(axis=2) > 30)
    assert changed > 2000, f"only {changed} pixels of the board changed"
    # the on-screen controls are the second way: the slider shows the tilt, the button levels it
    assert "Tilt x" in text_of(page)
    page.get_by_role("button", name="Level the board").click()
    wait_for(lambda: tab.play.session.command == (0.0, 0.0), 5, "a level board")
    page.get_by_role("button", name="Pause").click()
    wait_for(lambda: tab.play.session.phase is Phase.PAUSED, 5, "pause")
    steps = tab.play.session.snapshot().steps
    time.sleep(0.3)
    assert tab.play.session.snapshot().steps == steps
    page.get_by_role("button", name="Resume").click()
    wait_for(lambda: tab.play.session.snapshot().steps > steps, 5, "the game to resume")
    page.get_by_role("button", name="Reset").click()
    wait_for(lambda: tab.play.session.phase is Phase.READY and tab.play.session.snapshot().steps == 0, 5, "reset")
    # the sliders tilt the board too (and start the game)
    # (typed into the slider's box: arrow keys on the slider would also move viser's camera)
    box = text_input(page, "Tilt x (°)")
    box.fill("0.5")
    box.press("Enter")
    wait_for(lambda: tab.play.session.command[0] == pytest.approx(np.radians(0.5)), 5, "the slider's tilt")
    assert tab.play.session.phase is Phase.RUNNING
    page.get_by_role("button", name="Reset").click()
    wait_for(lambda: tab.play.session.phase is Phase.READY and tab.play.session.snapshot().steps == 0, 5, "reset")
    # the README's picture: the opening view, the board tilted, the marble rolling along the first corridor
    tab.view.reset_camera()
    wait_for(lambda: np.allclose(tab.client.camera.look_at, app_camera(tab.maze)[1], atol=1e-4), 5, "the view")
    push(page, tab, at=(w * 0.6, h * 0.5), by=(-0.02, 0.0), hold=0.8)
    close_notices(page)
    time.sleep(0.3)
    save_screenshot(page, screenshots / "app.png")
    # input-to-screen latency (`python -m tools.latency` prints it for any window size)
    from tools.latency import measure

    framings = tab.view.framings
    page.set_viewport_size({"width": SMALL[0], "height": SMALL[1]})
    wait_for(
        lambda: tab.view.framings > framings and np.allclose(tab.view.canvas_css_size or (0, 0), SMALL, atol=2),
        5,
        "the smaller window",
    )
    wait_for(
        lambda: np.allclose(tab.client.camera.look_at, tab.view.pose.look_at, atol=1e-4), 5, "the board framed in it"
    )
    result = measure(page, tab, trials=3)
    with capsys.disabled():
        print(f"\n{result.summary()} ({SMALL[0]}x{SMALL[1]} headless chromium, software WebGL)")
    assert result.server_median_ms < 300
    assert result.median_ms < 1000


def test_play_save_list_load_replay_and_export(ctx, make_app, pages, folders):
    app = make_app(maze=str(folders["mazes"] / "open.json"))
    page, tab = open_app(ctx, app, SMALL)
    pages(page)
    play_to_goal_by_dragging(page, tab)
    game = tab.play.session.finished_game()
    recorded = {k: v.copy() for k, v in game.recording.arrays().items()}
    result = game.result()
    assert result.completed and result.hole_falls == 1
    body = wait_for(lambda: "Save this game" in text_of(page) and text_of(page), 5, "the save form")
    assert "reached the goal" in body and "1 hole fall" in body
    name = text_input(page, "Player name")
    save = page.get_by_role("button", name="Save demonstration")
    for bad, message in [
        ("../../etc/passwd", "may use letters, digits, spaces"),
        ("x" * 10_000, "10,000 characters long"),
        ("", "enter a player name"),
    ]:
        name.fill(bad)
        time.sleep(0.3)  # viser sends text edits at most every ≈ 50 ms
        save.click()
        wait_for(lambda: message in text_of(page), 5, f"the message {message!r}")
        assert tab.play.session.phase is Phase.FINISHED  # the game is kept
    assert not folders["demos"].exists() or not list(folders["demos"].rglob("*.npz"))
    name.fill("Ada")
    time.sleep(0.3)
    save.click()
    files = wait_for(lambda: list(folders["demos"].rglob("*.npz")), 5, "the saved file")
    assert len(files) == 1 and files[0].parent.name == "test-open"
    back = load_game(files[0], tab.play.session.maze)
    for key, arr in recorded.items():
        np.testing.assert_array_equal(back.arrays[key], arr, err_msg=key)
    assert back.meta.player == "human:Ada" and back.meta.result == result
    wait_for(lambda: tab.play.session.phase is Phase.READY, 5, "a fresh game")  # the file is written just before
    # the Demonstrations panel lists it
    page.get_by_role("tab", name="Demonstrations").click()
    wait_for(lambda: "1 demonstration" in text_of(page) and "Ada" in text_of(page), 5, "the list")
    # replay it in the scene: it plays by itself, pauses, and scrubs
    page.get_by_role("button", name="Replay", exact=True).click()
    pb = wait_for(lambda: tab.replay.playback, 5, "the replay")
    wait_for(lambda: pb.frame().step > 20, 5, "the replay to play")
    fr = pb.frame()
    assert fr.position == tuple(back.position[fr.step])
    page.get_by_role("button", name="Pause replay").click()
    wait_for(lambda: not pb.playing, 5, "the replay to pause")
    head = pb.head
    time.sleep(0.3)
    assert pb.head == head
    shots = []
    time_slider = page.get_by_role("slider").last  # the replay's time slider is the last slider on the page
    for key, step in (("Home", -1), ("End", back.steps - 1)):
        time_slider.focus()
        page.keyboard.press(key)
        want = tuple(back.position[step]) if step >= 0 else tuple(back.meta.start.position)
        wait_for(lambda: tab.view._shown is not None and tab.view._shown[1] == want, 5, f"the scrub ({key})")
        time.sleep(0.4)
        shots.append(screenshot_array(page))
    moved = np.count_nonzero(np.abs(board_region(shots[1]) - board_region(shots[0])).sum(axis=2) > 30)
    assert moved > 200, f"only {moved} pixels differ between the start and the end of the replay"
    page.get_by_role("combobox", name="Speed").click()
    page.get_by_role("option", name="4×").click()
    wait_for(lambda: pb.speed == 4.0, 5, "the replay speed")
    page.get_by_role("button", name="Play replay").click()
    wait_for(lambda: pb.playing and pb.head < pb.duration, 5, "the replay to play again from the start")
    page.get_by_role("button", name="Stop replay").click()
    wait_for(lambda: tab.replay.playback is None, 5, "the replay to stop")
    # export a self-contained page, and watch it animate from file://
    page.get_by_role("button", name="Export replay page").click()
    html = folders["replays"] / f"{back.id}.html"
    wait_for(html.exists, 10, "the exported page")
    wait_for(lambda: f"wrote {html}" in text_of(page), 5, "the message with the page's path")
    link = page.get_by_role("link", name=f"{back.id}.html")  # viser offers the file as a download link too
    with page.expect_download() as download:
        link.click()
    assert download.value.suggested_filename == f"{back.id}.html"
    replay_page = pages(ctx.new_page())
    replay_page.set_viewport_size({"width": SMALL[0], "height": SMALL[1]})
    replay_page.goto(html.as_uri())
    replay_page.wait_for_selector("canvas", timeout=20000)
    first = screenshot_array(replay_page)

    def animates() -> bool:
        return np.count_nonzero(np.abs(screenshot_array(replay_page) - first).sum(axis=2) > 30) > 50

    wait_for(animates, 15, "the replay page to animate")


def test_two_tabs_record_at_once(ctx, make_app, pages, folders):
    app = make_app(maze=str(folders["mazes"] / "open.json"))
    (page_a, tab_a), (page_b, tab_b) = open_app(ctx, app, SMALL), open_app(ctx, app, SMALL)
    pages(page_a), pages(page_b)
    assert tab_a is not tab_b and tab_a.play.session is not tab_b.play.session
    # both games start (the marbles rest against the left wall), then each tab plays its own to the goal
    for page, tab in ((page_a, tab_a), (page_b, tab_b)):
        push(page, tab, at=(0.14, 0.16), by=(-0.01, 0.0))
    wait_for(
        lambda: tab_a.play.session.phase is Phase.RUNNING and tab_b.play.session.phase is Phase.RUNNING, 5, "both games"
    )
    push(page_a, tab_a, at=(0.14, 0.16), by=(0.06, 0.0))
    wait_for(lambda: tab_a.play.session.phase is Phase.FINISHED, 8, "the goal in tab A")
    assert tab_b.play.session.phase is Phase.RUNNING and tab_b.play.session.snapshot().position[0] < 0.1
    text_input(page_a, "Player name").fill("Ann")
    time.sleep(0.3)
    page_a.get_by_role("button", name="Save demonstration").click()
    wait_for(lambda: len(list(folders["demos"].rglob("*.npz"))) == 1, 5, "tab A's file")
    # tab B, mid-game, already lists tab A's game
    page_b.get_by_role("tab", name="Demonstrations").click()
    wait_for(lambda: "Ann" in text_of(page_b), 5, "tab A's game in tab B's list")
    page_b.get_by_role("tab", name="Play").click()
    push(page_b, tab_b, at=(0.14, 0.16), by=(0.06, 0.0))
    wait_for(lambda: tab_b.play.session.phase is Phase.FINISHED, 8, "the goal in tab B")
    text_input(page_b, "Player name").fill("Ben")
    time.sleep(0.3)
    page_b.get_by_role("button", name="Save demonstration").click()
    files = wait_for(
        lambda: sorted(folders["demos"].rglob("*.npz")) if len(list(folders["demos"].rglob("*.npz"))) == 2 else None,
        5,
        "two files",
    )
    players = sorted(load_game(f).meta.player for f in files)
    assert players == ["human:Ann", "human:Ben"]
    page_a.get_by_role("tab", name="Demonstrations").click()
    wait_for(lambda: "2 demonstrations" in text_of(page_a) and "Ben" in text_of(page_a), 5, "both games in tab A")
    # closing a tab leaves nothing behind; the other goes on
    thread_b = tab_b
    page_b.close()
    wait_for(lambda: thread_b.client.client_id not in app.tabs and not thread_b.alive, 5, "tab B to go away")
    assert tab_a.alive and len(app.tabs) == 1


def test_bad_maze_file_and_deleted_demonstrations(ctx, make_app, pages, folders):
    maze = Maze.model_validate(open_maze_json())
    store = DemoStore(folders["demos"])
    ids = []
    for k, player in enumerate(("human:Cy", "human:Di")):
        game = Game(maze)
        while not game.done:
            game.step(0.08, 0.0)
        ids.append(store.save(game, GameMeta.for_game(game, player, created=f"2025-01-0{k + 1}T12:00:00+00:00")).id)
    bad = open_maze_json()
    bad["start"] = [0.5, 0.5]
    (folders["mazes"] / "bad.json").write_text(json.dumps(bad))
    app = make_app(poll_seconds=3600)  # no automatic refresh: the test polls by hand
    page, tab = open_app(ctx, app, SMALL)
    pages(page)
    # a maze file that fails validation: a clear message, and the game goes on
    menu = page.get_by_role("combobox", name="Maze")
    menu.click()
    page.get_by_role("option", name=str(folders["mazes"] / "bad.json")).click()
    wait_for(lambda: "Maze not loaded" in text_of(page), 5, "the maze message")
    assert "bad.json is not a valid maze" in text_of(page) and "start (0.5, 0.5) is outside the field" in text_of(page)
    assert tab.play.session.maze.name == "brio-medium" and tab.alive
    wait_for(lambda: menu.input_value() == "brio-medium", 5, "the menu back on the maze in play")
    push(page, tab, at=(0.17, 0.115), by=(0.02, 0.0))
    assert tab.play.session.phase is Phase.RUNNING  # still playable
    menu.click()
    page.get_by_role("option", name=str(folders["mazes"] / "open.json")).click()
    wait_for(lambda: tab.play.session.maze.name == "test-open", 5, "the good maze file")
    assert tab.play.session.phase is Phase.READY
    wait_for(lambda: "Maze not loaded" not in text_of(page), 5, "the maze message to go")
    # a finished game that is not wanted: discarded, nothing written
    push(page, tab, at=(0.14, 0.16), by=(0.06, 0.0))
    wait_for(lambda: tab.play.session.phase is Phase.FINISHED, 8, "the goal")
    page.get_by_role("button", name="Discard").click()
    wait_for(lambda: tab.play.session.phase is Phase.READY, 5, "a fresh game")
    wait_for(lambda: "Save this game" not in text_of(page), 5, "the save form to go")
    assert len(list(folders["demos"].rglob("*.npz"))) == 2
    page.get_by_role("tab", name="Demonstrations").click()
    wait_for(lambda: "2 demonstrations" in text_of(page), 5, "the list")
    # the file goes while it is listed: replaying it says so, and the list follows
    pick = page.get_by_role("combobox", name="Demonstration")
    assert "Di" in pick.input_value()  # newest first
    store.path_of(ids[1], maze.name).unlink()
    page.get_by_role("button", name="Replay", exact=True).click()
    wait_for(lambda: "no demonstration" in text_of(page), 5, "the error")
    wait_for(lambda: "1 demonstration:" in text_of(page), 5, "the list without the deleted game")
    assert tab.replay.playback is None and tab.alive
    # delete the other one through the page, with confirmation
    page.get_by_role("button", name="Delete…").click()
    dialog = page.get_by_role("dialog")
    dialog.get_by_role("button", name="Cancel").click()
    time.sleep(0.3)
    assert store.path_of(ids[0], maze.name).exists()
    page.get_by_role("button", name="Delete…").click()
    page.get_by_role("dialog").get_by_role("button", name="Delete", exact=True).click()
    wait_for(lambda: "No demonstrations for this maze yet" in text_of(page), 5, "the empty list")
    assert not list(folders["demos"].rglob("*.npz"))
    # a file removed behind the app's back is noticed by the poll too
    game = Game(maze)
    while not game.done:
        game.step(0.08, 0.0)
    entry = store.save(game, GameMeta.for_game(game, "human:Ed"))
    app.library.poll()
    wait_for(lambda: "Ed" in text_of(page), 5, "a game added behind the app's back")
    entry.path.unlink()
    app.library.poll()
    wait_for(lambda: "No demonstrations for this maze yet" in text_of(page), 5, "the game removed behind its back")
