"""Watch a practised agent: the sessions offered on a maze, a session's player at its newest
checkpoint (a primitive agent with its marks, or a direct session's greedy table without), the
Watch panel's agent menu, and the whole thing in a real browser."""

from __future__ import annotations

import shutil
import time

import numpy as np
import pytest

from app.watch.panel import WatchPanel
from app.watch.practised import OBSERVATION, PolicyRun, load_practised, session_label, sessions_on
from app.watch.run import WatchRun, watch_text
from labyrinth_core.errors import LabyrinthError
from labyrinth_core.learning.agent import PrimitiveAgent
from labyrinth_core.sessions.direct import GreedyTablePolicy
from labyrinth_core.sessions.store import SessionStore
from labyrinth_core.sim.game import Game
from labyrinth_core.sim.maze import load_maze
from tests.app.practised_sessions import MAZE, played_sessions
from tools.browser import chromium_path, close_notices, open_app, save_screenshot, text_of, wait_for


@pytest.fixture(scope="module")
def sessions(tmp_path_factory):
    return played_sessions(tmp_path_factory.mktemp("watch-sessions") / "sessions.sqlite")


@pytest.fixture
def store(sessions):
    with SessionStore(sessions.db) as s:
        yield s


@pytest.fixture(scope="module")
def maze():
    return load_maze(MAZE)


# --- which sessions, and their players ---------------------------------------------------------
def test_only_the_sessions_on_the_tabs_maze_are_offered(store, sessions, maze):
    rows = store.list()
    on = sessions_on(rows, MAZE, maze)
    assert [r.id for r in on] == [sessions.primitive, sessions.direct, sessions.waiting]
    assert [r.id for r in sessions_on(rows, "brio-medium", load_maze("brio-medium"))] == [sessions.elsewhere]
    assert sessions_on(rows, "some/file.json", maze) == on  # a maze from a file: matched by its own name ...
    renamed = maze.model_copy(update={"name": "my-copy"})
    assert sessions_on(rows, "/abs/my-copy.json", renamed) == on  # ... or by its walls and holes
    gone = rows[0].model_copy(update={"config": rows[0].config.model_copy(update={"maze": "/no/such/maze.json"})})
    assert sessions_on([gone], MAZE, maze) == []  # a maze file that is gone: not offered
    labels = [session_label(r) for r in on]
    assert labels == [
        f"session {sessions.primitive} · primitives (tables) · done",
        f"session {sessions.direct} · direct · done",
        f"session {sessions.waiting} · primitives (tables) · queued",
    ]


def test_a_primitive_sessions_player_is_its_agent_at_the_newest_checkpoint(store, sessions, maze):
    practised = load_practised(store, sessions.primitive, maze)
    assert practised.is_primitive and isinstance(practised.player, PrimitiveAgent)
    assert practised.games == 2 and practised.row.id == sessions.primitive
    assert practised.player.practice.learning is False and practised.player.practice.updates > 0
    run = WatchRun.play_practised(maze, practised, seed=1, speed=4.0)
    assert type(run.agent_run).__name__ == "AgentRun" and len(run.agent_run.memory_positions()) == len(
        practised.player.memory
    )
    run.advance(120)
    fr = run.frame()
    assert fr.primitive >= 1 and fr.kind is not None  # the primitives show as for an observed agent
    text = watch_text(run, fr)
    assert (
        f"practised in session {sessions.primitive}, primitives (tables): 2 practice games at its newest checkpoint"
        in text
    )
    row = store.get(sessions.primitive)
    assert f"observed 2 demonstrations ({row.demo_ids[0]}, {row.demo_ids[1]})" in text
    # before any checkpoint a session's player is the agent it starts from
    early = load_practised(store, sessions.waiting, maze)
    assert early.games == 0 and early.is_primitive and early.player.practice.updates == 0
    first = WatchRun.play_practised(maze, early)
    text = watch_text(first, first.frame())
    assert f"practised in session {sessions.waiting}, primitives (tables): no checkpoint yet" in text


def test_a_direct_sessions_player_plays_greedily_without_primitives(store, sessions, maze):
    practised = load_practised(store, sessions.direct, maze)
    assert not practised.is_primitive and isinstance(practised.player, GreedyTablePolicy)
    run = WatchRun.play_practised(maze, practised, seed=0)
    assert isinstance(run.agent_run, PolicyRun) and run.agent_run.memory_positions().shape == (0, 2)
    run.advance(300)
    fr = run.frame()
    assert fr.step == 300 and fr.primitive == 0 and fr.kind is None and fr.memory_points == ()
    # the same game as the policy playing the game protocol by itself
    game = Game(maze)
    policy = practised.player
    policy.reset(0)
    for _ in range(300):
        game.step(*policy.act(game.observation()))
    assert fr.position == pytest.approx(tuple(game.sim.state.position)) and fr.tilt == pytest.approx(
        tuple(game.sim.state.tilt)
    )
    text = watch_text(run, fr)
    assert text.startswith("**Playing greedily**")
    assert f"practised in session {sessions.direct}, direct: 2 practice games at its newest checkpoint" in text
    assert "experiences" not in text


def test_a_session_on_another_maze_or_gone_is_refused_in_one_line(store, sessions, maze):
    with pytest.raises(
        LabyrinthError, match=f"session {sessions.elsewhere} practised on the maze brio-medium, not this"
    ):
        load_practised(store, sessions.elsewhere, maze)
    with pytest.raises(LabyrinthError, match="no session 999"):
        load_practised(store, 999, maze)


# --- the panel's agent menu ---------------------------------------------------------------------
class RecordingWatch:
    def __init__(self) -> None:
        self.calls: list[tuple] = []

    def watch(self, choice) -> None:
        self.calls.append(("observation", choice.k))

    def watch_session(self, sid: int, seed: int) -> None:
        self.calls.append(("session", sid, seed))

    def stop(self) -> None: ...
    def set_speed(self, speed: float) -> None: ...


def test_the_agent_menu_lists_sessions_and_keeps_the_one_picked(server, store, sessions, maze):
    feature = RecordingWatch()
    panel = WatchPanel(server.gui, feature)
    assert panel.agent.options == (OBSERVATION,) and panel.session() is None
    rows = sessions_on(store.list(), MAZE, maze)
    panel.show_sessions(rows)
    assert panel.agent.options == (OBSERVATION, *(session_label(r) for r in reversed(rows)))  # newest first
    panel.agent.value = session_label(rows[1])
    panel._agent_changed()
    assert panel.session() == sessions.direct
    assert not panel.mode.visible and not panel.k.visible and not panel.picker.visible and panel.seed.visible
    assert not panel.preset.visible  # a practised agent's settings are its session's
    panel.seed.value = "7"
    panel._watch()
    assert feature.calls == [("session", sessions.direct, 7)]
    # the session's state changes (its label with it): still the one picked
    changed = [r.model_copy(update={"state": "running"}) if r.id == sessions.direct else r for r in rows]
    panel.show_sessions(changed)
    assert panel.session() == sessions.direct and panel.agent.value == session_label(changed[1])
    # it is gone (another maze, say): back to the agent learned from observation
    panel.show_sessions([rows[0]])
    assert panel.session() is None and panel.agent.value == OBSERVATION and panel.mode.visible and panel.k.visible
    assert panel.preset.visible
    panel._watch()
    assert feature.calls[-1] == ("observation", 2)


# --- in a real browser ----------------------------------------------------------------------------
def pick_agent(page, label: str) -> None:
    page.get_by_role("combobox", name="Agent").click()
    page.get_by_role("option", name=label).click()


@pytest.mark.browser
@pytest.mark.skipif(chromium_path() is None, reason="needs Debian's chromium (apt-get install chromium)")
def test_watch_practised_agents_in_the_browser(ctx, make_app, pages, folders, sessions, screenshots):
    with SessionStore(sessions.db) as s:
        rows = {r.id: r for r in s.list()}
    db = folders["sessions"]  # the app's database: a copy of the module's, its queued sessions stopped
    shutil.copy(sessions.db, db)
    with SessionStore(db) as s:
        for sid in (sessions.waiting, sessions.elsewhere):
            s.request(sid, "stop")  # queued -> done ("stopped"): nothing for the service to start
    app = make_app(maze=MAZE)
    page, tab = open_app(ctx, app)
    pages(page)
    page.get_by_role("tab", name="Watch").click()
    primitive_label = session_label(rows[sessions.primitive])
    wait_for(lambda: primitive_label in tab.watch.panel.agent.options, 5, "the sessions in the Agent menu")
    # a primitive session's agent: it plays with its marks
    pick_agent(page, primitive_label)
    wait_for(lambda: tab.watch.panel.session() == sessions.primitive, 5, "the pick")
    page.get_by_role("combobox", name="Watch speed").click()
    page.get_by_role("option", name="4×").click()
    wait_for(lambda: tab.watch.panel.speed_value() == 4.0, 5, "the speed")
    page.get_by_role("button", name="Watch", exact=True).click()
    run = wait_for(lambda: tab.watch.run, 20, "the practised agent")
    assert run.practised.row.id == sessions.primitive and tab.watch.marks is not None
    start = run.frame().position

    def moved() -> bool:
        fr = run.frame()
        return np.hypot(fr.position[0] - start[0], fr.position[1] - start[1]) > 0.01 or fr.hole_falls + fr.resets > 0

    wait_for(moved, 10, "the agent to move the ball")
    wait_for(lambda: run.frame().primitive >= 2, 10, "the agent's primitives")
    wait_for(
        lambda: f"practised in session {sessions.primitive}, primitives (tables): 2 practice games" in text_of(page),
        5,
        "the status",
    )
    assert tab.watch.marks.subgoal.visible and not tab.view.path.visible
    close_notices(page)
    time.sleep(0.5)
    save_screenshot(page, screenshots / "watch-practised.png")
    # a direct session's player: greedy, no marks, the marked path back
    pick_agent(page, session_label(rows[sessions.direct]))
    wait_for(lambda: tab.watch.panel.session() == sessions.direct, 5, "the pick")
    page.get_by_role("button", name="Watch again", exact=True).click()
    run2 = wait_for(
        lambda: tab.watch.run if tab.watch.run is not run and tab.watch.run else None, 20, "the direct player"
    )
    assert run2.practised.row.id == sessions.direct and tab.watch.marks is None and tab.view.path.visible
    s0 = run2.frame().step
    wait_for(lambda: run2.frame().step > s0 + 120, 10, "the direct player's game to run")
    wait_for(lambda: "Playing greedily" in text_of(page), 5, "the greedy status")
    assert not any("/agent" in n for n in tab.client.scene._handle_from_node_name)
    page.get_by_role("button", name="Stop").click()
    wait_for(lambda: tab.watch.run is None, 5, "the agent to stop")
    assert tab.watch.panel.agent.options[0] == OBSERVATION
