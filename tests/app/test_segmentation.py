"""The app's Segmentation view: the overlay in the scene, the legend and table, and in a real browser.

The fast tests draw into a headless viser server's scene (no browser); the browser test opens
the app on a temporary copy of two shipped demonstrations, shows the segmentation of one and
takes the README's picture segmentation.png (see the `screenshots` fixture).
"""

from __future__ import annotations

import re
import time

import numpy as np
import pytest

from app.board.shapes import hex_rgb, symbol_segments
from app.segmentation.overlay import LAYERS, SegmentationOverlay
from app.segmentation.report import figure3_image, instances_table, legend_html, summary_text, wall_name
from labyrinth_core.demos.store import DemoStore
from labyrinth_core.segmentation import segment_game
from labyrinth_core.segmentation.primitives import PrimitiveType
from labyrinth_core.viz.figure3 import COLOURS, CONTACT
from labyrinth_core.viz.overlay import overlay_data
from labyrinth_core.viz.scene import build_board_scene
from tests.app.conftest import GAMES, copy_shipped
from tools.browser import browser, chromium_path, close_notices, open_app, save_screenshot, screenshot_array, wait_for


@pytest.fixture(scope="module")
def segmented(maze):
    game = DemoStore().load(GAMES[0], maze)
    seg = segment_game(game, maze, game_id=game.id)
    return seg, overlay_data(seg)


def nodes(scene) -> set[str]:
    return set(scene._handle_from_node_name)  # the scene's registry of live nodes (what a client is sent)


# --- the scene overlay, without a browser -------------------------------------------------
def test_symbols_are_distinct_shapes_centred_on_their_point():
    centre = np.array([0.1, 0.05])
    shapes = {}
    for kind in PrimitiveType:
        segs = symbol_segments(kind, centre[None], 0.012, z=0.001)
        assert segs.shape[1:] == (2, 3) and len(segs) >= 2 and segs.dtype == np.float32
        assert np.allclose(segs[..., 2], 0.001)
        v = segs[..., :2].reshape(-1, 2)
        assert np.allclose(v.mean(axis=0), centre, atol=1e-4), kind  # symmetric about the point
        assert np.abs(v - centre).max() <= 0.012 * 0.7  # about `size` across
        shapes[kind] = np.round(v - centre, 5)
        two = symbol_segments(kind, np.array([centre, centre + 0.05]), 0.012, z=0.001)
        assert len(two) == 2 * len(segs)  # one symbol per point
    kinds = list(shapes)
    for i, a in enumerate(kinds):
        for b in kinds[i + 1 :]:
            same = shapes[a].shape == shapes[b].shape and np.allclose(np.sort(shapes[a], 0), np.sort(shapes[b], 0))
            assert not same, f"{a} and {b} are drawn alike"
    assert hex_rgb("#d62728") == (214, 39, 40)
    with pytest.raises(ValueError, match="rrggbb"):
        hex_rgb("red")


def test_overlay_draws_the_segmentation_on_the_board_and_goes_away(server, maze, segmented):
    seg, data = segmented
    board = build_board_scene(server.scene, maze)
    overlay = SegmentationOverlay(server.scene, board, data)
    names = nodes(server.scene)
    assert set(overlay.node_names()) <= names
    assert all(n.startswith(f"{board.prefix}/segmentation/") for n in overlay.node_names())  # tilts with the board
    counts = seg.counts()
    for kind in PrimitiveType:
        name = f"{board.prefix}/segmentation/starts/{kind.value}"
        if counts[kind.value]:
            handle = server.scene._handle_from_node_name[name]
            one = symbol_segments(kind, np.zeros((1, 2)), 1.0, 0.0)
            assert len(handle.points) == counts[kind.value] * len(one)  # a symbol per instance of the type
            assert tuple(handle.colors.reshape(-1, 3)[0]) == hex_rgb(COLOURS[kind])
            start = np.array([p["position"] for p in data["primitives"] if p["kind"] == kind.value])
            assert np.allclose(handle.points[: len(one), :, :2].reshape(-1, 2).mean(axis=0), start[0], atol=1e-4)
            dots = server.scene._handle_from_node_name[f"{board.prefix}/segmentation/subgoals/{kind.value}"]
            goals = np.array([p["subgoal"] for p in data["primitives"] if p["kind"] == kind.value])
            assert np.allclose(dots.points[:, :2], goals, atol=1e-5)
        else:
            assert name not in names
    lines = server.scene._handle_from_node_name[f"{board.prefix}/segmentation/contacts"]
    assert len(lines.points) == sum(max(len(c["points"]) - 1, 0) for c in data["contacts"])
    assert tuple(lines.colors.reshape(-1, 3)[0]) == hex_rgb(CONTACT)
    traj = server.scene._handle_from_node_name[f"{board.prefix}/segmentation/trajectory"]
    assert len(traj.points) == seg.steps - len(data["trajectory"])  # every step joined to the next, but across a move
    for layer in LAYERS:
        overlay.set_visible(layer, False)
        assert not any(h.visible for h in overlay.layers[layer])
        overlay.set_visible(layer, True)
    with pytest.raises(ValueError, match="no layer"):
        overlay.set_visible("walls", False)
    overlay.remove()
    assert not any(n.startswith(f"{board.prefix}/segmentation") for n in nodes(server.scene))
    assert f"{board.prefix}/ball" in nodes(server.scene)  # the board stays


def test_legend_summary_and_table_follow_the_segmentation(maze, segmented):
    seg, data = segmented
    legend = legend_html(data)
    counts = seg.counts()
    for kind in PrimitiveType:
        assert kind.title in legend and COLOURS[kind] in legend
        assert re.search(rf"{kind.title} <span[^>]*>× {counts[kind.value]}<", legend)
    assert "wall contact" in legend and CONTACT in legend and "subgoal" in legend
    table = instances_table(data, maze).splitlines()
    rows = table[2:]
    truth = seg.to_dict()["instances"]
    assert len(rows) == len(truth) == len(seg.instances) > 10
    for k, (row, inst) in enumerate(zip(rows, truth), 1):
        cells = [c.strip() for c in row.strip("|").split("|")]
        assert cells[0] == str(k)
        assert cells[1] == PrimitiveType(inst["kind"]).title
        assert float(cells[2]) == pytest.approx(inst["start_time"], abs=0.006)
        assert float(cells[3]) == pytest.approx(inst["start_time"] + inst["duration"], abs=0.006)
        assert cells[4] == (", ".join(wall_name(w, maze) for w in inst["walls"]) or "–")
    text = summary_text(data, GAMES[0], seg.elapsed_ms)
    assert f"{len(seg.instances)} primitives" in text and f"{seg.coverage:.0%}" in text
    assert wall_name(0, maze) == "wall 0"
    assert wall_name(len(maze.walls) + 2, maze) == "frame (left)"
    empty = {**data, "primitives": []}
    assert instances_table(empty, maze) == "No primitive found in this game."


def test_figure3_picture(maze, segmented):
    image = figure3_image(maze, segmented[0], "test", dpi=30)
    assert image.dtype == np.uint8 and image.ndim == 3 and image.shape[2] == 3
    assert image.shape[0] > 200 and image.shape[1] > 200
    assert len(np.unique(image.reshape(-1, 3), axis=0)) > 50  # a drawing, not a blank


# --- in a real browser -------------------------------------------------------------------
def colour_pixels(img: np.ndarray, rgb: tuple[int, int, int], tol: int = 40) -> int:
    return int(np.count_nonzero(np.abs(img - np.array(rgb, np.int16)).sum(axis=2) < tol))


@pytest.mark.browser
@pytest.mark.skipif(chromium_path() is None, reason="needs Debian's chromium (apt-get install chromium)")
def test_segmentation_view_in_the_browser(maze, folders, make_app, screenshots):
    demos = copy_shipped(folders["demos"])
    truth = {g: segment_game(DemoStore(demos).load(g, maze), maze) for g in GAMES}
    app = make_app(mazes_dir=None)  # only the built-in mazes: a long file name in the menu would change the picture
    with browser(1280, 800) as ctx:
        page, tab = open_app(ctx, app)
        page.get_by_role("tab", name="Segmentation").click()
        menu = page.get_by_role("combobox", name="Game to segment")
        menu.click()
        page.get_by_role("option", name=re.compile(f"^{GAMES[0]} ")).click()
        time.sleep(0.3)
        before = screenshot_array(page)
        page.get_by_role("button", name="Show segmentation").click()
        overlay = wait_for(lambda: tab.segmentation.overlay, 10, "the overlay")
        seg = truth[GAMES[0]]
        assert tab.segmentation.segmented[0] == GAMES[0]
        assert set(overlay.node_names()) <= nodes(tab.client.scene)  # the overlay's nodes are in the tab's scene
        assert not tab.view.path.visible  # as in Figure 3, the marked path is left out
        # the table lists every instance, in order
        table = page.locator("table").filter(has_text="Roll To Corner").last
        wait_for(lambda: table.locator("tbody tr").count() == len(seg.instances), 10, "the table of instances")
        first = table.locator("tbody tr").first.inner_text()
        assert PrimitiveType(seg.instances[0].kind).title in first
        body = page.inner_text("body")
        assert f"{GAMES[0]}: {len(seg.instances)} primitives" in body
        for kind in PrimitiveType:
            assert kind.title in body  # the legend
        # the browser drew it: the contact colour and each type's colour are on the board
        close_notices(page)
        was = colour_pixels(before[:, :860], hex_rgb(CONTACT))

        def board() -> np.ndarray:
            return screenshot_array(page)[:, :860]

        def with_contacts() -> list[np.ndarray]:
            img = board()
            return [img] if colour_pixels(img, hex_rgb(CONTACT)) > 300 + was else []

        shot = wait_for(with_contacts, 10, "the contacts on the board")[0]
        for kind in PrimitiveType:
            if seg.counts()[kind.value]:
                assert colour_pixels(shot, hex_rgb(COLOURS[kind]), 60) > 30, kind
        page.mouse.move(1050, 35)  # onto the panel's title: its scroll bar fades, the camera stays
        time.sleep(1.0)
        save_screenshot(page, screenshots / "segmentation.png")
        # a layer off: the contacts go from the picture
        page.get_by_role("checkbox", name="Wall contacts").uncheck()
        wait_for(lambda: not overlay.layers["contacts"][0].visible, 5, "the contacts hidden")
        shown = colour_pixels(shot, hex_rgb(CONTACT))
        wait_for(lambda: colour_pixels(board(), hex_rgb(CONTACT)) < shown / 3, 10, "the contacts gone from the picture")
        # the Figure-3 picture in the panel
        page.get_by_role("button", name="Figure 3 picture").click()
        wait_for(lambda: tab.segmentation.panel.figure.visible, 10, "the picture")
        page.locator("img").last.wait_for(timeout=10000)
        # another game: the overlay follows the menu
        menu.click()
        page.get_by_role("option", name=re.compile(f"^{GAMES[1]} ")).click()

        def segmented_id() -> str | None:
            segmented = tab.segmentation.segmented
            return segmented[0] if segmented is not None else None

        wait_for(lambda: segmented_id() == GAMES[1], 10, "the second game's overlay")
        wait_for(lambda: table.locator("tbody tr").count() == len(truth[GAMES[1]].instances), 10, "its table")
        page.get_by_role("button", name="Hide segmentation").click()
        wait_for(lambda: tab.segmentation.overlay is None, 5, "the overlay to go")
        assert not any("/segmentation" in n for n in nodes(tab.client.scene))
        assert tab.view.path.visible
