"""Framing the camera on the part of the canvas the panel leaves free: the geometry alone, then the
app in a real browser at 1280 × 800, 1024 × 700 and 390 × 844 with the Practice panel open (the
board's corners, projected through the client's own camera, must miss the panel as the page lays
it out), and framed again when the window changes size."""

from __future__ import annotations

import time

import numpy as np
import pytest

from app.board.framing import (
    DEFAULT_WINDOW,
    CanvasScale,
    Rect,
    app_camera,
    board_corners,
    frame_board,
    free_rect,
    project,
    view_axes,
)
from labyrinth_core.sim.maze import Maze, load_maze
from tests.app.conftest import open_maze_json
from tools.browser import chromium_path, close_notices, open_app, save_screenshot, screen_point, wait_for

SIZES = ((1280, 800), (1024, 700), (390, 844))
PANEL_TAB = "Practice"  # the longest panel


def pixels(pose, corners: np.ndarray, size: tuple[float, float]) -> np.ndarray:
    return project(corners, np.array(pose.position), view_axes(), *size, pose.fov)


# --- the geometry --------------------------------------------------------------------------------
def test_the_free_rectangle_is_beside_the_panel_on_wide_pages_and_above_the_sheet_on_narrow_ones():
    wide = free_rect(1024, 700)
    assert wide == Rect(0.0, 0.0, 1024 - 15 - 384 - 8, 700.0)
    narrow = free_rect(390, 844)
    assert narrow.left == 0 and narrow.right == 390 and narrow.bottom == pytest.approx(0.4 * 844)
    assert free_rect(600, 800).right == pytest.approx(600 - 407)  # just above the breakpoint: beside the panel
    with pytest.raises(ValueError, match="must have a size"):
        free_rect(0, 700)


@pytest.mark.parametrize("maze_name", ["brio-medium", "open"])
@pytest.mark.parametrize("size", SIZES + ((1920, 1080), (600, 900), (2000, 400)))
def test_the_board_fills_the_free_rectangle_centred_with_a_margin(maze_name, size):
    maze = load_maze("brio-medium") if maze_name == "brio-medium" else Maze.model_validate(open_maze_json())
    corners = board_corners(maze, 0.14)
    pose = frame_board(corners, *size)
    px = pixels(pose, corners, size)
    rect = free_rect(*size)
    lo, hi = px.min(axis=0), px.max(axis=0)
    assert lo[0] >= rect.left and hi[0] <= rect.right and lo[1] >= rect.top and hi[1] <= rect.bottom
    # as large as it fits: one direction is filled up to the margin (a few % of the rectangle)
    slack = np.array([lo[0] - rect.left, rect.right - hi[0], lo[1] - rect.top, rect.bottom - hi[1]])
    margin = max(6.0, 0.03 * min(rect.width, rect.height))
    assert min(slack[0], slack[1]) == pytest.approx(margin, abs=0.5) or min(slack[2], slack[3]) == pytest.approx(
        margin, abs=0.5
    )
    # centred: the same slack on either side
    assert slack[0] == pytest.approx(slack[1], abs=0.5) and slack[2] == pytest.approx(slack[3], abs=0.5)
    # the camera orbits about a point on the board's plane, straight ahead of it
    ahead = np.array(pose.look_at) - np.array(pose.position)
    assert pose.look_at[2] == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(ahead / np.linalg.norm(ahead), view_axes()[2], atol=1e-12)


def test_a_tilted_board_stays_inside_the_box_that_is_framed(server):
    """The box holds the board at any tilt: the scene's own board, turned by viser, for random tilts."""
    from viser import transforms as tf

    from labyrinth_core.viz.scene import tilt_wxyz

    maze = load_maze("brio-medium")
    corners = board_corners(maze, 0.14)
    w, h = maze.field_size
    t = maze.frame_walls()[0].thickness
    top = max(0.012, 2 * maze.ball_radius)
    flat = np.array(
        [(sx * (w / 2 + t), sy * (h / 2 + t), z) for sx in (-1, 1) for sy in (-1, 1) for z in (-0.008, top)]
    )
    rng = np.random.default_rng(0)
    for tilt in [(0.14, 0.14), (-0.14, 0.14), (0.14, -0.14), (-0.14, -0.14), *rng.uniform(-0.14, 0.14, (50, 2))]:
        turned = flat @ tf.SO3(tilt_wxyz(tilt)).as_matrix().T
        assert np.all(turned.min(axis=0) >= corners.min(axis=0) - 1e-6)
        assert np.all(turned.max(axis=0) <= corners.max(axis=0) + 1e-6)
    # and it is no looser than it must be: the untilted board's width and height are the box's, near enough
    size = corners.max(axis=0) - corners.min(axis=0)
    assert size[0] == pytest.approx(w + 2 * t, rel=0.04) and size[1] == pytest.approx(h + 2 * t, rel=0.04)


def test_the_servers_default_camera_is_the_framing_of_a_default_page():
    maze = load_maze("brio-medium")
    assert app_camera(maze) == frame_board(board_corners(maze, 0.14), *DEFAULT_WINDOW)


def test_a_new_resolution_of_the_same_page_is_not_a_new_window():
    scale = CanvasScale()
    assert scale.css_size(1280, 800) == ((1280, 800), True)
    assert scale.css_size(1280, 800, moved=True) == ((1280, 800), False)  # the camera turned
    # viser drew the page at 3/4 resolution: the size arrives with the next camera move
    size, changed = scale.css_size(960, 600, moved=True)
    assert not changed and size == pytest.approx((1280, 800))
    size, changed = scale.css_size(768, 525)  # the window became 1024 x 700 (the camera unmoved)
    assert changed and size == pytest.approx((1024, 700))
    # a window made smaller in the same proportions is a new window too: its camera did not move
    size, changed = scale.css_size(576, 393.75)
    assert changed and size == pytest.approx((768, 525))


# --- in the browser ------------------------------------------------------------------------------
PANEL_RECT_JS = """() => {
  const tab = [...document.querySelectorAll('[role="tab"]')].find(e => e.textContent.trim() === 'Play');
  const r = tab.closest('.mantine-Paper-root').getBoundingClientRect();
  return [r.left, r.top, r.right, r.bottom];
}"""


def board_pixels(tab) -> np.ndarray:
    """The board box's corners, as the client's camera shows them (CSS px of the page)."""
    return np.array([screen_point(tab.client.camera, c) for c in board_corners(tab.maze, tab.view.drag.max_tilt)])


def settled_panel(page, timeout: float = 5.0) -> list[float]:
    """The panel's rectangle once it stays put: after a resize the page moves the panel back to the
    window's edge a moment later (measured at once, it can still be where the old window had it)."""
    last = None

    def still() -> list[float] | None:
        nonlocal last
        rect = page.evaluate(PANEL_RECT_JS)
        if rect == last:
            return rect
        last = rect
        time.sleep(0.5)
        return None

    return wait_for(still, timeout, "the panel to settle")


def assert_board_clear_of_panel(page, tab, size) -> None:
    px = board_pixels(tab)
    left, top, right, bottom = settled_panel(page)
    lo, hi = px.min(axis=0), px.max(axis=0)
    assert lo[0] >= 0 and lo[1] >= 0 and hi[0] <= size[0] and hi[1] <= size[1], f"the board leaves the page: {lo} {hi}"
    overlap_x = min(hi[0], right) - max(lo[0], left)
    overlap_y = min(hi[1], bottom) - max(lo[1], top)
    assert overlap_x <= 0 or overlap_y <= 0, f"the panel {left, top, right, bottom} covers the board {lo, hi}"
    # and the board is not lost in a corner: it takes a good part of the free space
    rect = free_rect(*size)
    assert (hi[0] - lo[0]) * (hi[1] - lo[1]) > 0.4 * rect.width * rect.height


def wait_until_framed(tab, size: tuple[int, int], after: int = 0) -> None:
    """Until the tab has framed its camera for a canvas of `size` and the browser shows that view."""
    view, camera = tab.view, tab.client.camera

    def framed_for_size() -> bool:
        # the CSS size the tab framed for: a loaded page may report its canvas at a lowered resolution
        css = view.canvas_css_size
        return view.framings > after and view.pose is not None and css is not None and np.allclose(css, size, atol=2)

    wait_for(framed_for_size, 5, f"the framing for {size}")
    wait_for(lambda: np.allclose(camera.look_at, view.pose.look_at, atol=1e-4), 5, "the framed view")


def open_panel(page, name: str) -> None:
    page.get_by_role("tab", name=name).click()
    time.sleep(0.5)


@pytest.mark.browser
@pytest.mark.skipif(chromium_path() is None, reason="needs Debian's chromium (apt-get install chromium)")
def test_the_whole_board_is_seen_beside_the_panel_at_every_size(ctx, make_app, pages, screenshots):
    app = make_app()
    for size in SIZES:
        page, tab = open_app(ctx, app, size=size)
        pages(page)
        open_panel(page, PANEL_TAB)
        wait_until_framed(tab, size)
        assert_board_clear_of_panel(page, tab, size)
        close_notices(page)
        time.sleep(0.3)
        save_screenshot(page, screenshots / f"framing-{size[0]}x{size[1]}.png")
        page.close()


@pytest.mark.browser
@pytest.mark.skipif(chromium_path() is None, reason="needs Debian's chromium (apt-get install chromium)")
def test_the_board_is_framed_again_when_the_window_changes_size(ctx, make_app, pages):
    app = make_app()
    # At a fixed resolution: a loaded page that lowers its drawing resolution while the window
    # changes size reports both at once, which no server can tell apart (CanvasScale's own test
    # above covers resolution changes).
    page, tab = open_app(ctx, app, size=SIZES[0], fixed_resolution=True)
    pages(page)
    open_panel(page, PANEL_TAB)
    for size in ((960, 600), SIZES[0], SIZES[2], SIZES[1]):  # the first in the same proportions as the page
        framings = tab.view.framings
        page.set_viewport_size({"width": size[0], "height": size[1]})
        wait_until_framed(tab, size, after=framings)
        assert_board_clear_of_panel(page, tab, size)
    # viser's client goes back to the server's initial camera by itself (its Reset View, and once
    # on opening a page, when the initial camera lands after the tab's framing): framed again
    framings, initial = tab.view.framings, app.initial_camera
    assert not np.allclose(tab.view.pose.position, initial.position)  # the 1024 x 700 framing is another
    tab.client.camera.position = initial.position
    tab.client.camera.look_at = initial.look_at
    wait_until_framed(tab, SIZES[1], after=framings)
    assert_board_clear_of_panel(page, tab, SIZES[1])
