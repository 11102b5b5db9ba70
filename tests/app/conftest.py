"""What the app's tests share: the test boards, shipped demonstrations, a headless viser server,
the app on temporary folders, a headless chromium and its pages, and where the README's screenshots go.

Screenshots go to a temporary folder, so `make test` changes no tracked file;
`make screenshots` points LABYRINTH_SCREENSHOTS at static/screenshots to refresh the README's.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from labyrinth_core.sim.maze import Maze, load_maze

REPO = Path(__file__).resolve().parents[2]
SHIPPED = REPO / "demos" / "brio-medium"
GAMES = ("teacher-0-000", "teacher-0-001")  # two shipped demonstrations the agent and the segmenter read
DT = 1 / 60
SCREENSHOTS_ENV = "LABYRINTH_SCREENSHOTS"
SMALL = (960, 600)  # software WebGL draws this twice as fast as 1280x800: used where the picture does not matter


def open_maze_json(goal_x: float = 0.12, holes: list | None = None) -> dict:
    """A board without inner walls: start on the left, the goal a few cm to its right, and a hole
    5.5 cm below the start (unless `holes` says otherwise)."""
    return {
        "name": "test-open",
        "field_size": [0.28, 0.23],
        "holes": holes if holes is not None else [{"centre": [0.05, 0.06]}],
        "path": [[0.05, 0.115], [0.25, 0.115]],
        "start": [0.05, 0.115],
        "goal": {"centre": [goal_x, 0.115], "radius": 0.012},
    }


def copy_shipped(root: Path, games: tuple[str, ...] = GAMES) -> Path:
    """A demonstration store at `root` holding copies of shipped brio-medium games."""
    (root / "brio-medium").mkdir(parents=True, exist_ok=True)
    for game_id in games:
        shutil.copy(SHIPPED / f"{game_id}.npz", root / "brio-medium")
    return root


@pytest.fixture(scope="module")
def maze() -> Maze:
    return load_maze("brio-medium")


@pytest.fixture
def server() -> Iterator[Any]:
    """A headless viser server (no browser) to draw into."""
    import viser

    with contextlib.redirect_stdout(io.StringIO()):
        srv = viser.ViserServer(port=0, verbose=False)
    yield srv
    with contextlib.redirect_stdout(io.StringIO()):
        srv.stop()


@pytest.fixture
def folders(tmp_path: Path) -> dict[str, Path]:
    mazes = tmp_path / "mazes"
    mazes.mkdir()
    (mazes / "open.json").write_text(json.dumps(open_maze_json()))
    return {
        "demos": tmp_path / "demos",
        "replays": tmp_path / "replays",
        "mazes": mazes,
        "sessions": tmp_path / "sessions.sqlite",
    }


@pytest.fixture
def make_app(folders: dict[str, Path]) -> Iterator[Any]:
    """make_app(maze=..., **AppConfig fields): the app on a free port and the temporary folders,
    stopped after the test."""
    from app.config import AppConfig
    from app.server import LabyrinthApp

    apps: list[LabyrinthApp] = []

    def make(maze: str = "brio-medium", **kw: Any) -> LabyrinthApp:
        folders_kw = {
            "demos_dir": folders["demos"],
            "replays_dir": folders["replays"],
            "mazes_dir": folders["mazes"],
            "sessions_db": folders["sessions"],
        }
        options = {**folders_kw, **kw}
        app = LabyrinthApp(AppConfig(port=0, maze=maze, **options))
        apps.append(app)
        return app

    yield make
    for app in apps:
        app.stop()


@pytest.fixture(scope="module")
def ctx() -> Iterator[Any]:
    """A headless chromium shared by the module's browser tests."""
    from tools.browser import browser

    with browser(1280, 800) as context:
        yield context


@pytest.fixture
def pages(ctx: Any) -> Iterator[Any]:
    """pages(page): close `page` after the test."""
    opened = []

    def track(page: Any) -> Any:
        opened.append(page)
        return page

    yield track
    for page in opened:
        if not page.is_closed():
            page.close()


@pytest.fixture
def screenshots(tmp_path: Path) -> Path:
    """Where a test writes its README picture: $LABYRINTH_SCREENSHOTS if set, else a temporary folder."""
    folder = os.environ.get(SCREENSHOTS_ENV)
    return Path(folder) if folder else tmp_path / "screenshots"
