"""Driving the app from a real browser (Debian's chromium through playwright): used by the
browser tests and by `python -m tools.latency`. Never downloads a browser.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

CHROMIUM = "/usr/bin/chromium"
FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]


def chromium_path() -> str | None:
    """Debian's chromium, if installed (`apt-get install chromium`)."""
    return CHROMIUM if Path(CHROMIUM).exists() else shutil.which("chromium")


@contextlib.contextmanager
def browser(width: int = 1280, height: int = 800) -> Iterator[Any]:
    """A headless chromium context with a throw-away profile; closed (and the profile removed) on exit."""
    from playwright.sync_api import sync_playwright

    exe = chromium_path()
    if exe is None:
        raise RuntimeError("chromium is not installed: apt-get install -y chromium")
    with tempfile.TemporaryDirectory(prefix="labyrinth-chromium-") as profile, sync_playwright() as p:
        ctx = p.chromium.launch_persistent_context(
            profile,
            executable_path=exe,
            headless=True,
            args=FLAGS,
            viewport={"width": width, "height": height},
            accept_downloads=True,
        )
        try:
            yield ctx
        finally:
            ctx.close()


def open_app(
    ctx: Any, app: Any, size: tuple[int, int] | None = None, timeout: float = 20.0, fixed_resolution: bool = False
) -> tuple[Any, Any]:
    """Open the app in a new page (of `size` pixels, default the context's); returns
    (page, the server's Tab for it) once the board is drawn. `fixed_resolution`: the page keeps
    drawing at one pixel per CSS pixel (viser's `?fixedDpr=1`) instead of lowering its resolution
    when frames are slow, so the canvas sizes it reports are the window's."""
    before = set(app.tabs)
    page = ctx.new_page()
    if size is not None:
        page.set_viewport_size({"width": size[0], "height": size[1]})
    page.goto(app.url + ("?fixedDpr=1" if fixed_resolution else ""))
    page.wait_for_selector("canvas", timeout=timeout * 1000)
    deadline = time.monotonic() + timeout
    tab = None
    while time.monotonic() < deadline:
        new = [t for cid, t in list(app.tabs.items()) if cid not in before]
        if new and new[0].view.board is not None:
            tab = new[0]
            try:
                _ = tab.client.camera.position  # known once the browser has reported its camera
                break
            except AssertionError:
                pass
        time.sleep(0.05)
    if tab is None:
        raise TimeoutError("the app did not create a tab for the page")
    page.get_by_role("tab", name="Play").wait_for(timeout=timeout * 1000)
    close_notices(page)
    wait_until_shown_framed(tab, timeout)
    return page, tab


def wait_until_shown_framed(tab: Any, timeout: float = 20.0, steady: float = 0.5) -> None:
    """Until the page's camera shows the tab's framing and has kept it for `steady` s. On opening,
    viser's client may go back to the server's initial camera once after the tab framed its
    page; the tab then frames it again (app.board.view), and a pointer aimed before that misses."""
    view, camera = tab.view, tab.client.camera
    since: list[float] = []

    def steady_framed() -> bool:
        pose = view.pose
        shown = (
            pose is not None
            and np.allclose(camera.position, pose.position, atol=1e-4)
            and np.allclose(camera.look_at, pose.look_at, atol=1e-4)
        )
        if not shown:
            since.clear()
            return False
        if not since:
            since.append(time.monotonic())
        return time.monotonic() - since[0] >= steady

    wait_for(steady_framed, timeout / WAIT_SCALE, "the page's camera to show the board framed")


def close_notices(page: Any) -> None:
    """Close viser's notifications (e.g. 'Software WebGL rendering detected').

    With a DOM click, not the mouse: a mouse click that times out on a slow page can leave the
    page's button pressed (the timeout came between the press and the release), and that page
    then takes no press of a later drag; seen in about one page opening in eight."""
    for button in page.locator(".mantine-Notification-closeButton").all():
        with contextlib.suppress(Exception):  # gone since it was listed
            button.dispatch_event("click", timeout=1000)


def screen_point(camera: Any, world: np.ndarray) -> tuple[float, float]:
    """Pixel (x, y) in the page of a world point, through the tab's camera (OpenCV convention)."""
    from viser import transforms as tf

    rot = tf.SO3(np.asarray(camera.wxyz)).as_matrix()  # camera to world
    p = rot.T @ (np.asarray(world, dtype=float) - np.asarray(camera.position))
    if p[2] <= 0:
        raise ValueError(f"point {world} is behind the camera")
    w, h = camera.image_width, camera.image_height
    f = (h / 2) / np.tan(camera.fov / 2)
    return float(w / 2 + f * p[0] / p[2]), float(h / 2 + f * p[1] / p[2])


def board_point(tab: Any, x: float, y: float) -> tuple[float, float]:
    """Pixel of the board point (x, y) in board coordinates (metres from the field's corner), board level."""
    w, h = tab.maze.field_size
    return screen_point(tab.client.camera, np.array([x - w / 2, y - h / 2, 0.0]))


def drag(page: Any, start: tuple[float, float], end: tuple[float, float], steps: int = 6, hold: float = 0.0) -> None:
    """Press at `start`, move to `end` in `steps` moves, wait `hold` s, release."""
    page.mouse.move(*start)
    page.mouse.down()
    for k in range(1, steps + 1):
        f = k / steps
        page.mouse.move(start[0] + f * (end[0] - start[0]), start[1] + f * (end[1] - start[1]))
    if hold:
        time.sleep(hold)
    page.mouse.up()


def push(
    page: Any, tab: Any, at: tuple[float, float], by: tuple[float, float], hold: float = 0.0, steps: int = 3
) -> None:
    """Grab the board at board point `at` and push the pointer `by` metres across the board;
    returns once the app has seen the drag end.

    If no drag at all reaches the app, the push is made once more (said on stderr), as a
    person would push again. A push that the app saw start but not end fails, and so does a
    second push unseen. (Pushes were lost, about one page opening in eight, while
    `close_notices` clicked with the mouse: see there.)"""
    for attempt in (1, 2):
        started, ended = tab.view.drags_started, tab.view.drags_ended
        drag(page, board_point(tab, *at), board_point(tab, at[0] + by[0], at[1] + by[1]), steps, hold)
        try:
            wait_for(lambda: tab.view.drags_ended > ended, 5, "the server to see the end of the drag")
            return
        except TimeoutError:
            if attempt == 2 or tab.view.drags_started > started:
                raise
            print(f"push at {at}: no drag reached the app; pushing again", file=sys.stderr)


def text_of(page: Any) -> str:
    """The page's visible text."""
    return page.inner_text("body")


def text_input(page: Any, label: str) -> Any:
    """The text box of a viser `add_text` field (its <label for> does not point at the input)."""
    return page.locator(
        f"xpath=//label[normalize-space(text())='{label}']/ancestor::div[contains(@class, 'mantine-Flex-root')][1]//input[not(@type='hidden')]"
    )


# Browser tests wait on a headless browser with software WebGL; a busy 2-core machine can be
# several times slower than a quiet one, so every wait gets this much slack (passing waits
# return as soon as their condition holds, so this costs nothing when things go well).
WAIT_SCALE = float(os.environ.get("LABYRINTH_TEST_WAIT_SCALE", "3"))


def wait_for(predicate: Any, timeout: float = 10.0, what: str = "condition") -> Any:
    timeout *= WAIT_SCALE
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.05)
    raise TimeoutError(f"timed out after {timeout} s waiting for {what}")


def screenshot_array(page: Any, **kwargs: Any) -> np.ndarray:
    import io

    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(page.screenshot(**kwargs))).convert("RGB"), dtype=np.int16)


def save_screenshot(page: Any, path: Path, min_changed: float = 0.01) -> bool:
    """Write the page's picture (for the README) unless it differs from the one already there only
    in details that change from run to run (the clock, where the marble is): no churn, yet a change
    to the app's look (more than `min_changed` of the pixels) is always picked up. True if written."""
    import io
    import os

    from PIL import Image

    png = page.screenshot()
    if path.exists():
        old = np.asarray(Image.open(path).convert("RGB"), dtype=np.int16)
        new = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=np.int16)
        if old.shape == new.shape and np.mean(np.abs(old - new).sum(axis=2) > 30) < min_changed:
            return False
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_bytes(png)
    os.replace(tmp, path)
    return True
