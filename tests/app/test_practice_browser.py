"""The Practice tab in a real browser (Debian's chromium through playwright), on the spiral maze
with 2 of its shipped demonstrations and short sessions (one runs until the test stops it):

- a session started from the page gains points on its curve; the tab that started it closes and
  another tab sees it go on to the end; a person playing meanwhile keeps a 60 Hz game (the frame
  pacing with and without a running session is printed);
- the server stops mid-session, a new server on the same database lists the session with its
  games, and Resume takes it to the end;
- "Against the baseline" starts the direct learner on the same demonstrations and seed, and
  Compare overlays the two curves (the README's picture).
"""

from __future__ import annotations

import os
import shutil
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from app.practice.panel import session_label
from labyrinth_core.learning.presets import DEFAULT_PRESET, preset
from labyrinth_core.sessions.store import SessionStore
from tests.app.conftest import REPO, SMALL
from tools.browser import (
    chromium_path,
    close_notices,
    open_app,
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
MAZE = "spiral"
LONG_SESSION = 500  # games: a session that runs until the test stops it
RESTART_GAMES = (
    100  # games: more than an idle machine plays while a server stops (direct games can take well under 0.1 s)
)


@pytest.fixture
def demos(tmp_path) -> Path:
    root = tmp_path / "spiral-demos"
    (root / MAZE).mkdir(parents=True)
    for i in range(3):
        shutil.copy(REPO / "demos" / MAZE / f"teacher-0-00{i}.npz", root / MAZE)
    return root


def open_page(ctx: Any, pages: Any, app: Any, size: tuple[int, int] | None = None) -> tuple[Any, Any]:
    """A page of the app (closed after the test) and its tab; a loaded machine may take long to show the panel."""
    page, tab = open_app(ctx, app, size, timeout=60.0)
    return pages(page), tab


def number_box(page: Any, label: str) -> Any:
    """The visible number box labelled `label` (Watch has boxes of the same names in its hidden panel)."""
    return text_input(page, label).locator("visible=true")


def type_number(page: Any, label: str, value: int, handle: Any) -> None:
    """Type `value` into the box (a text box: the form checks its numbers itself) and wait until the server holds it. viser's page sends every
    input through one ~50 ms throttle that keeps only the newest message of a burst, so a second box
    typed within 50 ms of the first (a test types that fast; no person does) drops the first one."""
    box = number_box(page, label)
    for attempt in range(3):
        box.fill(str(value))
        box.press("Enter")
        try:
            wait_for(lambda: handle.value == str(value), 2, f"{label} = {value} on the server")
            return
        except TimeoutError:
            if attempt == 2:
                raise


def choose(page: Any, menu: str, option: str) -> None:
    page.get_by_role("combobox", name=menu).click()
    page.get_by_role("option", name=option, exact=True).click()


def start_session(
    page: Any, tab: Any, learner: str, games: int, k: int = 2, seed: int = 0, preset: str = DEFAULT_PRESET
) -> int:
    """Fill the Practice tab's form and press Start; returns the new session's id."""
    page.get_by_role("tab", name="Practice").click()
    before = {r.id for r in tab.sessions.rows()}
    panel = tab.practice.panel
    if panel.learner.value != learner:
        choose(page, "Learner", learner)
        wait_for(lambda: panel.learner.value == learner, 5, "the learner on the server")
    if panel.preset.value != preset:
        choose(page, "Preset", preset)  # Watch's Preset menu is in a hidden panel: only this one is offered
        wait_for(lambda: panel.preset.value == preset, 5, "the preset on the server")
    type_number(page, "k (demonstrations)", k, panel.picker.k)
    type_number(page, "Seed", seed, panel.seed)
    type_number(page, "Games", games, panel.games)
    wanted = {
        "learner": learner,
        "q": "tables",
        "preset": preset,
        "seed": seed,
        "games": games,
        "demos": k,
        "demo_ids": None,
    }
    wait_for(lambda: panel.choice() == wanted, 5, "the form")
    page.get_by_role("button", name="Start", exact=True).click()
    new = wait_for(lambda: {r.id for r in tab.sessions.rows()} - before, 10, "the session to be queued")
    (sid,) = new
    wait_for(lambda: tab.practice.selected == sid, 5, "the session to open")
    return sid


def curve_points(tab: Any) -> int:
    return len(tab.practice.panel.curve.data[0])


def plot_picture(page: Any, index: int = 0) -> np.ndarray:
    return screenshot_array(page.locator(".uplot").locator("visible=true").nth(index))


def pacing(tab: Any, seconds: float) -> tuple[np.ndarray, float]:
    """Over the next `seconds`: the tab loop's frame intervals (ms) and the Play game's steps per second."""
    t0, s0 = time.perf_counter(), tab.play.session.snapshot().steps
    time.sleep(seconds)
    elapsed, steps = time.perf_counter() - t0, tab.play.session.snapshot().steps - s0
    return np.diff([t for t in list(tab.frame_starts) if t >= t0]) * 1000, steps / elapsed


def pacing_text(frames: np.ndarray, steps_per_s: float) -> str:
    return (
        f"frame interval median {np.median(frames):.1f} ms, 95th percentile {np.percentile(frames, 95):.1f} ms, "
        f"max {frames.max():.1f} ms ({len(frames)} frames); the game steps {steps_per_s:.1f} times a second"
    )


def roll(page: Any, tab: Any, tilt_degrees: float) -> None:
    """Start a game on the Play tab with the board tilted, so that the ball rolls and poses stream."""
    page.get_by_role("tab", name="Play").click()
    page.get_by_role("button", name="Reset").click()
    wait_for(lambda: tab.play.session.snapshot().steps == 0, 5, "a fresh game")
    box = text_input(page, "Tilt x (°)")
    box.fill(f"{tilt_degrees:g}")
    box.press("Enter")
    wait_for(lambda: tab.play.session.snapshot().steps > 10, 5, "the game to run")


# --- acceptance -------------------------------------------------------------------------------
def test_a_session_grows_its_curve_outlives_its_tab_and_leaves_play_smooth(ctx, pages, make_app, demos, capsys):
    app = make_app(maze=MAZE, demos_dir=demos)
    player, play_tab = open_page(ctx, pages, app, SMALL)
    starter, tab = open_page(ctx, pages, app, SMALL)
    roll(player, play_tab, 0.6)
    idle = pacing(play_tab, 2.5)
    # More games than any machine plays during the test (0.1-2 s each): it is stopped at the end.
    sid = start_session(starter, tab, "direct", games=LONG_SESSION)
    empty = plot_picture(starter)
    assert curve_points(tab) == 0
    wait_for(lambda: tab.sessions.row(sid).state == "running", 20, "a worker to take the session")
    roll(player, play_tab, -0.6)
    busy = pacing(play_tab, 2.5)
    assert tab.sessions.row(sid).state == "running"  # it ran all along
    wait_for(lambda: curve_points(tab) >= 1, 20, "the curve's first point")
    wait_for(
        lambda: f"of {LONG_SESSION}" in text_of(starter) and "running: game" in text_of(starter), 5, "the status line"
    )
    time.sleep(0.5)
    assert np.abs(plot_picture(starter) - empty).sum(axis=2).astype(bool).sum() > 50  # the point is drawn
    with capsys.disabled():
        print(
            f"\nPlay's 60 Hz loop, {SMALL[0]}x{SMALL[1]} headless chromium, {os.cpu_count()} cores:"
            f"\n  no session running: {pacing_text(*idle)}\n  a session running:  {pacing_text(*busy)}"
        )
    for frames, steps_per_s in (idle, busy):
        assert np.median(frames) < 25 and steps_per_s > 40  # loose: a loaded machine must not fail it
    # the starting tab closes: the session is the server's and goes on
    client_id = tab.client.client_id
    starter.close()
    wait_for(lambda: client_id not in app.tabs and not tab.alive, 5, "the starting tab to go")
    assert tab.sessions.row(sid).state in ("running", "queued")
    closed_at = tab.sessions.row(sid).games_done
    player.get_by_role("tab", name="Practice").click()
    wait_for(lambda: play_tab.practice.selected == sid, 5, "the other tab to open the session")
    wait_for(lambda: play_tab.sessions.row(sid).games_done >= closed_at + 2, 40, "games after the tab closed")
    wait_for(lambda: len(play_tab.practice.panel.curve.data[0]) >= closed_at + 2, 5, "the other tab's curve")
    player.get_by_role("button", name="Stop", exact=True).locator("visible=true").click()
    wait_for(lambda: "stopped after" in text_of(player), 40, "the session to stop in the other tab")
    row = play_tab.sessions.row(sid)
    assert row.state == "done" and row.reason == "stopped" and row.games_done < LONG_SESSION
    assert [g.game for g in SessionStore(app.sessions.db_path).games(sid)] == list(range(row.games_done))


def test_a_session_stopped_with_its_server_resumes_on_the_next_one(ctx, pages, make_app, demos, folders):
    first = make_app(maze=MAZE, demos_dir=demos)
    page, tab = open_page(ctx, pages, first, SMALL)
    sid = start_session(page, tab, "direct", games=RESTART_GAMES)
    store = SessionStore(folders["sessions"])  # read at once, not through the hub's twice-a-second poll
    wait_for(lambda: store.get(sid).games_done >= 1, 40, "a finished game")
    first.stop()  # mid-session: it pauses after the game in progress (or is interrupted)
    page.close()
    row = store.get(sid)
    assert row.state == "paused" and 1 <= row.games_done < RESTART_GAMES, row
    second = make_app(maze=MAZE, demos_dir=demos)
    page, tab = open_page(ctx, pages, second, SMALL)
    page.get_by_role("tab", name="Practice").click()
    wait_for(lambda: tab.practice.selected == sid, 5, "the session to be listed")
    text = text_of(page)
    assert f"paused after {row.games_done} of {RESTART_GAMES} games" in text and "#1 · direct · spiral · seed 0" in text
    assert curve_points(tab) == row.games_done  # its games came with it
    page.get_by_role("button", name="Resume", exact=True).click()
    wait_for(lambda: f"done: {RESTART_GAMES} of {RESTART_GAMES} games" in text_of(page), 120, "the session to finish")
    assert curve_points(tab) == RESTART_GAMES
    assert [g.game for g in store.games(sid)] == list(range(RESTART_GAMES))


def test_compare_the_agent_against_the_baseline(ctx, pages, make_app, demos, screenshots):
    app = make_app(maze=MAZE, demos_dir=demos, mazes_dir=None)
    page, tab = open_page(ctx, pages, app)
    agent = start_session(page, tab, "primitives", games=4, seed=3)
    wait_for(lambda: tab.sessions.row(agent).state == "done", 40, "the agent's session")
    page.get_by_role("button", name="Against the baseline").click()
    base = wait_for(
        lambda: tab.practice.selected if tab.practice.selected != agent else None, 10, "the baseline session"
    )
    a, b = tab.sessions.row(agent), tab.sessions.row(base)
    assert b.config.learner == "direct" and b.demo_ids == a.demo_ids and b.config.seed == 3
    page.get_by_text("Compare", exact=True).click()
    for sid in (agent, base):
        page.get_by_role("checkbox", name=f"#{sid} ·", exact=False).check()
    wait_for(lambda: len(tab.practice.panel.overlay.series) == 3, 5, "two sessions overlaid")
    wait_for(lambda: tab.sessions.row(base).state == "done", 40, "the baseline's session")
    wait_for(lambda: not np.isnan(tab.practice.panel.overlay.data[2]).any(), 5, "the baseline's whole curve")
    x, ya, yb = tab.practice.panel.overlay.data
    assert list(x) == [1, 2, 3, 4] and np.all(np.isfinite(ya)) and np.all(np.isfinite(yb))
    plots = page.locator(".uplot").locator("visible=true")
    wait_for(lambda: plots.count() == 2, 5, "the overlay in the page")
    legend = plots.nth(1).inner_text()
    assert session_label(a) in legend and session_label(b) in legend, legend
    # the agent's session on the board and its curve, with the comparison below (README picture)
    choose(page, "Open", next(o for o in tab.practice.panel.session.handle.options if o.startswith(f"#{agent} ")))
    wait_for(lambda: tab.practice.selected == agent and tab.practice_board.active, 10, "the agent's last game")
    assert tab.board_holder() is tab.practice_board
    page.get_by_text("New session", exact=True).click()  # folded: the curve in view
    page.mouse.move(1070, 300)
    page.mouse.wheel(0, -3000)  # the panel from its top: the tabs, then the session
    time.sleep(1.0)
    close_notices(page)
    # viser's "software WebGL" notice can come late and resist its close button: the picture leaves it out
    page.add_style_tag(content=".mantine-Notification-root { display: none !important; }")
    page.mouse.move(1050, 35)
    time.sleep(1.0)
    save_screenshot(page, screenshots / "practice.png")


def test_quick_start_clicks_queue_one_session_and_say_why(ctx, pages, make_app, demos):
    """Twenty quick clicks on Start with the same settings: one session, and the page says why no more."""
    app = make_app(maze=MAZE, demos_dir=demos)
    page, tab = open_page(ctx, pages, app, SMALL)
    sid = start_session(page, tab, "direct", games=LONG_SESSION)
    start = page.get_by_role("button", name="Start", exact=True)
    for _ in range(20):
        start.click()
    wait_for(lambda: "with the same settings is already" in text_of(page), 20, "the page to say why")
    assert [r.id for r in SessionStore(app.sessions.db_path).list()] == [sid]
    app.sessions.service.stop_session(sid)


def test_a_session_practises_with_the_preset_picked_in_the_page(ctx, pages, make_app, demos):
    """Pick paper in the Practice tab's Preset menu and Start: the session queued and played has the
    paper preset's settings, and the page names the preset beside it."""
    app = make_app(maze=MAZE, demos_dir=demos)
    page, tab = open_page(ctx, pages, app, SMALL)
    sid = start_session(page, tab, "primitives", games=1, preset="paper")
    row = tab.sessions.row(sid)
    paper = preset("paper")
    assert row.config.preset == "paper"
    assert row.config.observation == paper.learner and row.config.practice == paper.practice
    wait_for(lambda: session_label(row) in text_of(page), 10, "the session's label in the page")
    assert session_label(row).endswith(" · paper preset")
    wait_for(lambda: tab.sessions.row(sid).state == "done", 180, "the paper session's game")
    wait_for(lambda: curve_points(tab) == 1, 10, "its game on the curve")
