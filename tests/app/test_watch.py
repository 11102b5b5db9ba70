"""Watch the agent in the app: picking demonstrations, the agent's paced game, its marks, and the
whole thing in a real browser (learn from 2 shipped demonstrations, watch at 4x, stop, restart,
close the tab)."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import numpy as np
import pytest

from app.recording import DemoLibrary
from app.watch.marks import AgentMarks
from app.watch.run import AgentBuilder, WatchChoice, WatchRun, choose_demos, watch_text
from labyrinth_core.demos.gamefile import GameMeta
from labyrinth_core.demos.store import DemoStore
from labyrinth_core.errors import LabyrinthError
from labyrinth_core.sim.game import Game, GameRules
from labyrinth_core.sim.maze import Maze
from labyrinth_core.sim.notices import describe_result
from labyrinth_core.viz.figure3 import COLOURS
from labyrinth_core.viz.scene import build_board_scene
from tests.app.conftest import DT, GAMES, copy_shipped, open_maze_json
from tools.browser import browser, chromium_path, close_notices, open_app, save_screenshot, wait_for


@pytest.fixture(scope="module")
def demos_dir(tmp_path_factory) -> Path:
    return copy_shipped(tmp_path_factory.mktemp("watch-demos"))


@pytest.fixture(scope="module")
def library(demos_dir) -> DemoLibrary:
    return DemoLibrary(DemoStore(demos_dir))


@pytest.fixture(scope="module")
def agent(library, maze):
    return AgentBuilder(library).build(maze, library.entries(maze))


# --- picking the demonstrations -------------------------------------------------------------
def test_choose_demos_at_random_with_a_seed_or_ticked():
    entries = DemoStore().list("brio-medium")
    picks = {s: [e.id for e in choose_demos(entries, WatchChoice(k=3, seed=s))] for s in range(4)}
    assert all(len(p) == len(set(p)) == 3 for p in picks.values())
    assert picks[0] == [e.id for e in choose_demos(list(reversed(entries)), WatchChoice(k=3, seed=0))]  # order-free
    assert len({tuple(p) for p in picks.values()}) > 1  # the seed decides
    chosen = choose_demos(entries, WatchChoice(mode="chosen", ids=("teacher-0-007", "teacher-0-002")))
    assert [e.id for e in chosen] == ["teacher-0-007", "teacher-0-002"]
    for choice, message in [
        (WatchChoice(k=51), "asked for 51 demonstrations at random but this maze has 50"),
        (WatchChoice(mode="chosen"), "tick at least one demonstration"),
        (WatchChoice(mode="chosen", ids=("gone",)), "demonstration gone is no longer in the database"),
    ]:
        with pytest.raises(LabyrinthError, match=message):
            choose_demos(entries, choice)
    with pytest.raises(LabyrinthError, match="no demonstrations for this maze yet"):
        choose_demos([], WatchChoice())
    with pytest.raises(ValueError):
        WatchChoice(k=0)


def test_random_pick_skips_games_that_gave_up(tmp_path):
    maze = Maze.model_validate(open_maze_json(holes=[]))
    store = DemoStore(tmp_path)
    game = Game(maze, GameRules(max_game_seconds=1.0))
    while not game.done:
        game.step(-0.05, 0.0)
    entry = store.save(game, GameMeta.for_game(game, "human:Quitter"))
    entries = DemoLibrary(store).entries(maze)
    with pytest.raises(LabyrinthError, match="none of this maze's demonstrations reached the goal"):
        choose_demos(entries, WatchChoice(k=1))
    assert choose_demos(entries, WatchChoice(mode="chosen", ids=(entry.id,)))[0].id == entry.id  # ticked: allowed


def test_builder_keeps_the_last_agent(library, maze):
    builder = AgentBuilder(library)
    entries = library.entries(maze)
    a = builder.build(maze, entries)
    assert builder.build(maze, entries) is a and builder.builds == 1
    b = builder.build(maze, entries[:1])
    assert b is not a and builder.builds == 2 and len(b.memory) < len(a.memory)


# --- the agent's game ---------------------------------------------------------------------
def test_agent_run_is_paced_by_the_clock_at_its_speed(agent, maze):
    run = WatchRun.play(maze, agent, list(GAMES), seed=0, speed=4.0)
    t = 50.0
    assert run.catch_up(t) == [] and run.frame().step == 0  # the first call starts the clock
    for k in range(1, 61):  # one second of 60 Hz frames at 4x: 240 steps
        run.catch_up(t + k * DT + 1e-9)
    assert run.frame().step == 240
    run.set_speed(1.0, t + 1.0 + 1e-9)
    for k in range(1, 31):
        run.catch_up(t + 1.0 + k * DT + 2e-9)
    assert run.frame().step == 270
    before = run.frame().step
    run.catch_up(t + 30.0)  # a stall of half a minute is skipped, not raced through
    assert run.frame().step - before <= 6
    with pytest.raises(ValueError):
        run.set_speed(0.0)


def test_agent_run_plays_to_the_end_and_shows_its_primitives(agent, maze):
    run = WatchRun.play(maze, agent, list(GAMES), seed=3, speed=4.0)
    seen, notices, t = [], [], 0.0
    run.catch_up(t)
    assert watch_text(run, run.frame()).startswith("**Starting…**")
    while not run.done and t < 400:
        t += DT
        notices += run.catch_up(t)
        fr = run.frame()
        if fr.primitive and (not seen or seen[-1] != fr.primitive):
            text = watch_text(run, fr)
            assert fr.done or f"### {fr.kind.title}\n\nprimitive #{fr.primitive}, subgoal at " in text
            assert f"{fr.hole_falls} falls · {fr.resets} resets · 4×" in text
            seen.append(fr.primitive)
            rec = agent.log.records[fr.primitive - 1]
            assert fr.kind is rec.kind and fr.subgoal == pytest.approx(tuple(rec.subgoal[:2]))
            np.testing.assert_array_equal(np.reshape(fr.memory_points, (-1, 2)), agent.memory.states[rec.used, :2])
            np.testing.assert_array_equal(np.reshape(fr.memory_subgoals, (-1, 2)), agent.memory.subgoals[rec.used, :2])
            assert sum(fr.memory_weights) == pytest.approx(1.0)
    res = run.result()
    assert res is not None and run.done and run.agent_run.error is None
    end = watch_text(run, run.frame())
    assert ("**Goal!** The agent reached the goal" if res.completed else "**Time is up.**") in end
    assert f"+ {res.hole_falls + res.resets} × 10 s)" in end
    assert f"learned from 2 demonstrations ({GAMES[0]}, {GAMES[1]}): {len(agent.memory)} experiences" in end
    assert len(seen) > 10 and seen == sorted(seen)
    kinds = [n.kind for n in notices]
    assert kinds[-1] in ("goal", "gave_up")
    assert kinds.count("hole") == res.hole_falls and kinds.count("reset") == res.resets
    assert all(n.where is not None for n in notices if n.kind in ("hole", "reset"))
    # the same seed plays the same game; the game is the game protocol's, penalties and all
    again = WatchRun.play(maze, agent, list(GAMES), seed=3)
    again.advance(run.agent_run.game.steps + 5)
    assert again.result() == res
    assert res.time == pytest.approx(res.play_time + 10.0 * (res.hole_falls + res.resets))


def test_a_failing_agent_ends_its_game_with_a_message(agent, maze, monkeypatch):
    run = WatchRun.play(maze, agent, list(GAMES))
    run.advance(10)

    def broken(obs):
        raise FloatingPointError("no subgoal")

    monkeypatch.setattr(agent, "act", broken)
    notices = run.advance(5)
    assert [n.kind for n in notices] == ["failed"] and "FloatingPointError: no subgoal" in notices[0].message
    assert watch_text(run, run.frame()).startswith("**Stopped:** the agent stopped at 0.2 s")
    assert run.done and run.agent_run.error and run.agent_run.game.steps == 10 and run.advance(5) == []


def test_agent_marks_follow_the_primitive(agent, maze, server):
    board = build_board_scene(server.scene, maze)
    run = WatchRun.play(maze, agent, list(GAMES))
    marks = AgentMarks(server, board, run.agent_run.memory_positions())
    registry = server.scene._handle_from_node_name
    assert set(marks.node_names()) <= set(registry)
    assert len(marks.memory.points) == len(agent.memory)
    assert marks.show(run.frame()) and not marks.subgoal.visible  # nothing chosen yet
    run.advance(1)
    fr = run.frame()
    assert marks.show(fr) and not marks.show(fr)  # sent once per primitive
    assert marks.subgoal.visible and tuple(marks.subgoal.position[:2]) == pytest.approx(fr.subgoal)
    assert marks.label.text == f"{fr.kind.title} #1"
    np.testing.assert_allclose(marks.used.points[:, :2], np.reshape(fr.memory_points, (-1, 2)), atol=1e-6)
    assert tuple(np.asarray(marks.subgoal.colors).reshape(-1, 3)[0]) == tuple(
        int(COLOURS[fr.kind][i : i + 2], 16) for i in (1, 3, 5)
    )
    marks.remove()
    assert not any(n.startswith(f"{board.prefix}/agent") for n in registry)


# --- in a real browser ----------------------------------------------------------------------
def agent_threads(client_id: int) -> list[threading.Thread]:
    """Live threads that could be stepping this tab's agent: its loop, or anything named for an agent."""
    return [t for t in threading.enumerate() if t.is_alive() and (t.name == f"tab-{client_id}" or "agent" in t.name)]


@pytest.mark.browser
@pytest.mark.skipif(chromium_path() is None, reason="needs Debian's chromium (apt-get install chromium)")
def test_watch_the_agent_in_the_browser(demos_dir, make_app, screenshots):
    app = make_app(demos_dir=demos_dir, mazes_dir=None)  # only the built-in mazes, as in the README picture
    with browser(1280, 800) as ctx:
        page, tab = open_app(ctx, app)
        page.get_by_role("tab", name="Watch").click()
        # tick the two demonstrations to learn from (ticking switches to "the ones ticked below")
        page.get_by_text("Demonstrations to learn from").click()
        for game_id in GAMES:
            page.get_by_role("checkbox", name=game_id).check()
        wait_for(lambda: tab.watch.panel.choice().ids == GAMES, 5, "the ticks")
        assert tab.watch.panel.choice().mode == "chosen"
        page.get_by_role("combobox", name="Watch speed").click()
        page.get_by_role("option", name="4×").click()
        wait_for(lambda: tab.watch.panel.speed_value() == 4.0, 5, "the speed")
        page.get_by_role("button", name="Watch", exact=True).click()
        run = wait_for(lambda: tab.watch.run, 20, "the agent")
        assert agent_threads(tab.client.client_id) == [tab._thread]  # the agent plays in the tab's own loop
        assert run.speed == 4.0 and run.agent_run.demo_ids == list(GAMES)
        marks = tab.watch.marks
        assert set(marks.node_names()) <= set(tab.client.scene._handle_from_node_name)
        assert not tab.view.path.visible  # the marked path's blue would pass for Roll Off Wall's
        # it plays: the ball moves, the primitive shown changes, the subgoal marker is on the board
        start, t0, s0 = run.frame().position, time.monotonic(), run.frame().step
        labels = set()
        while time.monotonic() - t0 < 3.0:
            text = page.inner_text("body")
            labels |= {line for line in text.splitlines() if line.startswith("primitive #")}
            time.sleep(0.2)
        fr = run.frame()
        rate = (fr.step - s0) * DT / (time.monotonic() - t0)
        assert rate > 2.0, f"the agent played only {rate:.1f}x real time"
        assert np.hypot(fr.position[0] - start[0], fr.position[1] - start[1]) > 0.01 or fr.hole_falls + fr.resets
        assert len(labels) >= 2, labels
        assert marks.subgoal.visible and marks.label.text.endswith(f"#{marks._shown}")
        assert f"learned from 2 demonstrations ({GAMES[0]}, {GAMES[1]})" in page.inner_text("body")
        # the game ends under the game protocol, and says how (a seeded game: the same picture every run)
        wait_for(lambda: run.done, 40, "the agent's game to end")
        res = run.result()
        wait_for(lambda: f"The agent {describe_result(res)}." in page.inner_text("body"), 5, "the result")
        time.sleep(0.5)
        close_notices(page)
        time.sleep(0.5)
        page.mouse.move(1050, 35)  # onto the panel's title: its scroll bar fades, the camera stays
        time.sleep(1.0)
        save_screenshot(page, screenshots / "watch.png")
        # stop: the board is the player's again
        page.get_by_role("button", name="Stop").click()
        wait_for(lambda: tab.watch.run is None, 5, "the agent to stop")
        assert not any("/agent" in n for n in tab.client.scene._handle_from_node_name)
        assert tab.view.path.visible
        steps = run.agent_run.game.steps
        time.sleep(0.3)
        assert run.agent_run.game.steps == steps
        # restart: the same agent (not rebuilt), a fresh game
        page.get_by_role("button", name="Watch", exact=True).click()
        run2 = wait_for(lambda: tab.watch.run, 10, "the agent again")
        assert run2 is not run and tab.watch.builder.builds == 1
        wait_for(lambda: run2.agent_run.game.steps > 30, 5, "the second game to run")
        # closing the tab stops its agent
        client_id = tab.client.client_id
        page.close()
        wait_for(lambda: client_id not in app.tabs and not tab.alive, 5, "the tab to go")
        assert tab.watch.run is None and agent_threads(client_id) == []
        steps = run2.agent_run.game.steps
        time.sleep(0.3)
        assert run2.agent_run.game.steps == steps
