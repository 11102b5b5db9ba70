"""The offline 3D replay page and the board scene it is built from."""

from __future__ import annotations

import base64
import os
import re

import msgspec
import numpy as np
import pytest
import zstandard

from labyrinth_core import Event, load_maze
from labyrinth_core.demos.gamefile import GameMeta, load_game, save_game
from labyrinth_core.errors import LabyrinthError
from labyrinth_core.viz.replay import replay_frames, write_replay_html
from labyrinth_core.viz.scene import tilt_wxyz, wall_mesh


@pytest.fixture(scope="module")
def game(falls_game, tmp_path_factory):
    """A saved game with hole falls, loaded back as the replay command would."""
    path = tmp_path_factory.mktemp("g") / "falls.npz"
    save_game(path, falls_game, GameMeta.for_game(falls_game, "teacher:1", created="2025-01-31T12:00:00+00:00"))
    loaded = load_game(path)
    assert len(loaded.steps_with(Event.HOLE)) > 0
    return loaded


def _scene(html: str) -> dict:
    """Decode the .viser recording that viser embeds in the page."""
    b64 = re.search(r'window\.__VISER_EMBED_DATA__="([^"]+)"', html).group(1)
    raw = base64.b64decode(b64)
    size = int.from_bytes(raw[:8], "little")
    inner = zstandard.ZstdDecompressor().decompress(raw[8:], max_output_size=size)
    n = int.from_bytes(inner[:8], "little")
    return msgspec.msgpack.decode(inner[8 : 8 + n])


def test_replay_page_is_written_self_contained_with_the_scene(tmp_path, game, maze):
    out = tmp_path / "sub" / "replay.html"
    info = write_replay_html(game, maze, out, fps=30)
    html = out.read_text(encoding="utf-8")
    assert (
        info.path == out
        and info.bytes == len(html.encode())
        and [p.name for p in out.parent.iterdir()] == ["replay.html"]
    )
    # Self-contained: no script, style or image is fetched from anywhere.
    assert not re.search(r'(src|href)="(https?:)?//', html)
    assert "<script" in html and "__VISER_EMBED_DATA__" in html
    scene = _scene(html)
    names = {msg.get("name") for _, msg in scene["messages"]}
    for node in (
        "/board",
        "/board/maze",
        "/board/maze/walls",
        "/board/maze/holes",
        "/board/maze/path",
        "/board/maze/start",
        "/board/maze/goal",
        "/board/maze/ball",
        "/board/maze/base",
    ):
        assert node in names, node
    falls = game.steps_with(Event.HOLE)
    assert {f"/board/maze/marks/fall-{k}" for k in falls} <= names
    # The board tilts as recorded, frame by frame, over the game's duration.
    tilts = [
        (t, msg["wxyz"])
        for t, msg in scene["messages"]
        if msg["type"] == "SetOrientationMessage" and msg["name"] == "/board"
    ]
    assert 0.9 * info.frames < len(tilts) <= info.frames + 1  # one per frame; viser drops unchanged values
    assert tilts[-1][0] == pytest.approx(game.time[-1])
    assert np.allclose(tilts[-1][1], tilt_wxyz(game.tilt[-1]))
    assert scene["durationSeconds"] == pytest.approx(game.time[-1] + 1.0)
    balls = [
        msg["position"]
        for _, msg in scene["messages"]
        if msg["type"] == "SetPositionMessage" and msg["name"] == "/board/maze/ball"
    ]
    assert np.allclose(balls[-1][:2], game.position[-1])
    assert 0.6 * info.frames < len(balls) <= info.frames + 2  # unchanged positions are not resent
    assert info.frames == pytest.approx(game.time[-1] * 30, rel=0.05)
    assert len(html) < 2_000_000


def test_frames_are_downsampled_but_keep_every_failure(game):
    frames = replay_frames(game, fps=30)
    assert np.all(np.diff(frames) > 0) and frames[-1] == game.steps - 1
    for k in game.steps_with(Event.HOLE):
        assert k in frames and k + 1 in frames or k == game.steps - 1
    assert len(replay_frames(game, fps=10)) < len(frames) < game.steps
    with pytest.raises(LabyrinthError):
        replay_frames(game, fps=0)


def test_replay_refuses_another_maze(tmp_path, game):
    with pytest.raises(LabyrinthError, match="not played on maze 'brio-easy'"):
        write_replay_html(game, load_maze("brio-easy"), tmp_path / "x.html")
    assert list(tmp_path.iterdir()) == []


def test_failed_write_leaves_nothing(tmp_path, game, maze, monkeypatch):
    out = tmp_path / "r.html"
    out.write_text("old page")

    def fail(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", fail)
    with pytest.raises(LabyrinthError, match="No space left"):
        write_replay_html(game, maze, out)
    monkeypatch.undo()
    assert [p.name for p in tmp_path.iterdir()] == ["r.html"] and out.read_text() == "old page"


def _rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    w, x, y, z = q
    u = np.array([x, y, z])
    return v + 2 * np.cross(u, np.cross(u, v) + w * v)


def test_tilt_lowers_the_edge_the_ball_rolls_to():
    for tilt, edge in (
        ((0.1, 0.0), [1, 0, 0]),
        ((-0.1, 0.0), [-1, 0, 0]),
        ((0.0, 0.1), [0, 1, 0]),
        ((0.0, -0.1), [0, -1, 0]),
    ):
        q = tilt_wxyz(tilt)
        assert np.linalg.norm(q) == pytest.approx(1.0)
        lowered = _rotate(q, np.array(edge, float))
        assert lowered[2] == pytest.approx(-np.sin(0.1), abs=1e-3)
    assert np.allclose(tilt_wxyz((0.0, 0.0)), [1, 0, 0, 0])


def test_wall_mesh_faces_point_outwards(maze):
    verts, faces = wall_mesh(maze.walls[:5], height=0.01)
    assert faces.shape == (5 * 12, 3) and verts.shape == (5 * 8, 3)
    for i in range(5):
        box = verts[8 * i : 8 * i + 8]
        centre = box.mean(axis=0)
        for f in faces[12 * i : 12 * i + 12]:
            a, b, c = verts[f]
            normal = np.cross(b - a, c - a)
            assert np.dot(normal, (a + b + c) / 3 - centre) > 0


CHROMIUM = "/usr/bin/chromium"
BROWSER_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]


@pytest.mark.browser
@pytest.mark.skipif(not os.path.exists(CHROMIUM), reason="needs Debian's chromium")
def test_page_plays_offline_in_a_browser(tmp_path, game, maze):
    import io
    import time

    from PIL import Image
    from playwright.sync_api import sync_playwright

    out = write_replay_html(game, maze, tmp_path / "replay.html").path
    with sync_playwright() as p:
        ctx = p.chromium.launch_persistent_context(
            str(tmp_path / "profile"),
            executable_path=CHROMIUM,
            headless=True,
            args=BROWSER_FLAGS,
            viewport={"width": 800, "height": 600},
        )
        try:
            page = ctx.new_page()
            requests: list[str] = []
            page.on("request", lambda r: requests.append(r.url))
            page.goto(out.as_uri())
            page.wait_for_selector("canvas", timeout=20_000)
            # The offline player's time box: the first number input of its bottom bar.
            clock = (
                "() => { const v = Array.from(document.querySelectorAll('input')).map(e => parseFloat(e.value))"
                ".filter(x => !isNaN(x)); return v.length ? Math.max(...v) : -1; }"
            )
            page.wait_for_function(f"({clock})() >= 0", timeout=20_000)
            deadline = time.time() + 20
            first = page.evaluate(clock)
            while page.evaluate(clock) < first + 0.5 and time.time() < deadline:
                time.sleep(0.2)
            assert page.evaluate(clock) >= first + 0.5  # the player's clock runs: the game plays back
            shot = Image.open(io.BytesIO(page.screenshot())).convert("RGB")
        finally:
            ctx.close()
    pixels = np.asarray(shot.crop((200, 150, 600, 450)), dtype=int)
    drawn = np.abs(pixels - 255).sum(axis=2) > 60  # not the white background
    assert drawn.mean() > 0.3  # the board fills the middle of the view
    assert all(u.startswith(("file:", "data:", "blob:")) for u in requests), requests
