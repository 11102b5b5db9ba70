"""The Watch tab's preset, without a browser: the panel offers the library's presets, the agent that
learns from observation is built with the chosen preset's settings (and, under paper, only from
games without a failure), and its status says which."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import pytest

from app.presets import PRESET_HINT
from app.recording import DemoLibrary
from app.sessions import SessionHub
from app.watch.feature import WatchFeature
from app.watch.practised import learner_text
from app.watch.run import WatchChoice, choose_demos, watch_text
from labyrinth_core.demos.store import DemoEntry, DemoStore
from labyrinth_core.errors import LabyrinthError
from labyrinth_core.learning.build import agent_from_games
from labyrinth_core.learning.config import LearnerConfig
from labyrinth_core.learning.presets import DEFAULT_PRESET, PRESETS, preset
from labyrinth_core.sessions.config import preset_fields, session_config
from labyrinth_core.sessions.store import SessionRow
from labyrinth_core.sim.maze import Maze
from labyrinth_core.viz.scene import BoardScene, build_board_scene
from tests.app.conftest import GAMES, copy_shipped


class View:
    """The board view's side of Watch: the board's scene, and what was asked of it."""

    def __init__(self, board: BoardScene) -> None:
        self.board = board
        self.covered: dict[str, bool] = {}

    def clear_marks(self) -> None: ...

    def cover_path(self, overlay: str, covered: bool) -> None:
        self.covered[overlay] = covered

    def show(self, tilt: tuple[float, float], ball: tuple[float, float]) -> None: ...


class WatchTab:
    """A tab's parts that the Watch feature reads (its GUI and scene are a real viser server's)."""

    def __init__(self, server: Any, library: DemoLibrary, hub: SessionHub, maze: Maze) -> None:
        self.client = server
        self.library = library
        self.sessions = hub
        self.maze = maze
        self.maze_label = maze.name
        self.closed = False
        self.view = View(build_board_scene(server.scene, maze))
        self.holder: Any = None

    def take_board(self, feature: Any) -> None:
        self.holder = feature


@pytest.fixture
def library(tmp_path: Path) -> DemoLibrary:
    return DemoLibrary(DemoStore(copy_shipped(tmp_path / "demos")))


@pytest.fixture
def hub(tmp_path: Path) -> SessionHub:
    hub = SessionHub(tmp_path / "sessions.sqlite")
    hub.poll()
    return hub


def with_falls(entry: DemoEntry, falls: int) -> DemoEntry:
    result = entry.meta.result.model_copy(update={"hole_falls": falls, "penalties": falls})
    return dataclasses.replace(entry, meta=entry.meta.model_copy(update={"result": result}))


def test_under_the_paper_preset_games_with_a_failure_are_neither_picked_nor_taken(library, maze):
    clean, fell = library.entries(maze)
    entries = [clean, with_falls(fell, 2)]
    assert [e.id for e in choose_demos(entries, WatchChoice(k=2))] == list(GAMES)  # the default takes both
    assert [e.id for e in choose_demos(entries, WatchChoice(k=1, preset="paper"))] == [clean.id]
    with pytest.raises(LabyrinthError, match="has 1 that reached the goal without a fall or reset"):
        choose_demos(entries, WatchChoice(k=2, preset="paper"))
    ticked = WatchChoice(mode="chosen", ids=(fell.id,), preset="paper")
    with pytest.raises(LabyrinthError, match=f"demonstration {fell.id} has falls or resets: the paper preset"):
        choose_demos(entries, ticked)
    assert choose_demos(entries, ticked.model_copy(update={"preset": "default"}))[0].id == fell.id


def test_watch_builds_its_agent_with_the_chosen_presets_settings(server, library, hub, maze):
    tab = WatchTab(server, library, hub, maze)
    feature = WatchFeature(tab)
    panel = feature.panel
    assert panel.preset.options == PRESETS and panel.preset.value == DEFAULT_PRESET
    assert panel.preset.hint == PRESET_HINT and "the paper's method, every departure" in PRESET_HINT
    feature.show_demos(library.entries(maze))
    assert panel.choice().k == len(GAMES)  # k at random: both shipped games
    panel._watch()
    default_run = feature.run
    assert default_run is not None and tab.holder is feature and not panel.message.visible
    assert default_run.agent_run.agent.config == LearnerConfig() == preset("default").learner
    assert "preset" not in watch_text(default_run, default_run.frame()) and "preset" not in panel.status.content

    panel.preset.value = "paper"
    panel._watch()
    run = feature.run
    assert run is not default_run and feature.builder.builds == 2  # another preset: another agent, not the kept one
    paper = preset("paper").learner
    assert run.agent_run.agent.config == paper and run.preset == "paper"
    assert panel.status.content.startswith("**Learning** from 2 demonstrations with the paper preset: ")
    games = [library.load(game_id, maze) for game_id in GAMES]
    assert len(run.agent_run.agent.memory) == len(agent_from_games(maze, games, paper).memory)
    assert len(run.agent_run.agent.memory) != len(default_run.agent_run.agent.memory)  # the switches changed it
    assert f"learned from 2 demonstrations ({GAMES[0]}, {GAMES[1]}) · paper preset: " in watch_text(run, run.frame())
    panel._watch()  # the same preset again: the kept agent
    assert feature.builder.builds == 2 and feature.run.agent_run.agent is run.agent_run.agent
    feature.close()


def test_a_practised_agent_of_the_paper_preset_is_named_with_it():
    def row(name: str, learner: str = "primitives") -> SessionRow:
        config = session_config(learner=learner, **preset_fields(name))
        return SessionRow(id=1, created="2026-01-01T00:00:00Z", config=config, state="done", demo_ids=["a"])

    assert learner_text(row("paper")) == "primitives (tables) · paper preset"
    assert learner_text(row("default")) == "primitives (tables)"
    assert learner_text(row("paper", "direct")) == "direct"  # the presets set no direct learner's settings


@pytest.mark.parametrize(
    "box,typed,message",
    [
        ("k", "999", "k must be from 1 to 50 (got 999)"),
        ("k", "1e2", "k must be a whole number from 1 to 50 (got '1e2')"),
        ("seed", "-1", "The seed must be a whole number"),
    ],
)
def test_a_mistyped_or_out_of_range_k_or_seed_is_told_and_nothing_starts(
    server, library, hub, maze, box, typed, message
):
    tab = WatchTab(server, library, hub, maze)
    feature = WatchFeature(tab)
    panel = feature.panel
    feature.show_demos(library.entries(maze))
    getattr(panel, box).value = typed
    panel._watch()
    assert feature.run is None and panel.message.visible and message in panel.message.content, panel.message.content
    getattr(panel, box).value = "1"
    panel._watch()
    assert feature.run is not None and not panel.message.visible
    feature.close()
