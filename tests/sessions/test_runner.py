"""Running sessions through the store: queueing checks, checkpoints, requests, failures, resuming."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from labyrinth_core.demos.store import DemoStore
from labyrinth_core.errors import Terminated
from labyrinth_core.learning.agent import PrimitiveAgent
from labyrinth_core.sessions import runner
from labyrinth_core.sessions.config import SessionConfig, SessionConfigError
from labyrinth_core.sessions.direct import GreedyTablePolicy
from labyrinth_core.sessions.errors import SessionDatabaseError
from labyrinth_core.sessions.runner import experience_scales, new_session, practised_agent, run_session, run_session_job
from labyrinth_core.sessions.store import SessionStore
from labyrinth_core.sim.game import GameRules, run_game
from labyrinth_core.sim.maze import load_maze

MAZE = "brio-easy"


@pytest.fixture
def store(tmp_path: Path):
    s = SessionStore(tmp_path / "sessions.sqlite")
    yield s
    s.close()


def config(learner: str = "primitives", games: int = 4, **kw) -> SessionConfig:
    cap = 600.0 if learner.startswith("primitives") else 20.0  # direct games capped short: they wander
    return SessionConfig(
        **{
            "maze": MAZE,
            "learner": learner,
            "demos": 2,
            "games": games,
            "checkpoint_every": 2,
            "max_game_seconds": cap,
            **kw,
        }
    )


def results(store: SessionStore, sid: int) -> list[dict]:
    return [g.model_dump(exclude={"wall_s"}) for g in store.games(sid)]


class Failing:
    """A learner whose play raises at game `at` (once)."""

    def __init__(self, real, at: int) -> None:
        self.real, self.at = real, at

    def play(self, game: int):
        if game == self.at:
            self.at = -1
            raise RuntimeError("the board caught fire")
        return self.real.play(game)

    def __getattr__(self, name: str):
        return getattr(self.real, name)


# --- queueing ------------------------------------------------------------------------------------


def test_new_session_picks_seeded_demonstrations_and_the_teacher_mean(store: SessionStore) -> None:
    a, b, c = (new_session(store, config(seed=s)) for s in (3, 3, 4))
    ra, rb, rc = (store.get(i) for i in (a, b, c))
    assert ra.state == "queued" and len(ra.demo_ids) == 2
    assert ra.demo_ids == rb.demo_ids != rc.demo_ids
    teacher = [e.meta.result.time for e in DemoStore().list(MAZE)]
    assert ra.teacher_mean == pytest.approx(np.mean(teacher))
    ids = DemoStore().list(MAZE)[5:7]
    given = store.get(new_session(store, config(demos=None, demo_ids=[e.id for e in ids])))
    assert given.demo_ids == [e.id for e in ids]


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"demos": None, "demo_ids": ["teacher-0-000", "nobody-9"]}, "no completed demonstration 'nobody-9'"),
        ({"demos": 51}, "asked for 51 demonstrations but .* has 50"),
        ({"maze": "no/such/maze.json"}, "the maze does not load: no maze 'no/such/maze.json'"),
    ],
)
def test_new_session_refuses_in_one_line_and_creates_nothing(store: SessionStore, change: dict, message: str) -> None:
    with pytest.raises(SessionConfigError, match=message) as err:
        new_session(store, config(**change))
    assert "\n" not in str(err.value)
    assert store.list() == []


def test_new_session_refuses_a_maze_without_demonstrations(store: SessionStore, tmp_path: Path) -> None:
    with pytest.raises(SessionConfigError, match="has 0 completed ones for maze 'brio-easy'"):
        new_session(store, config(demos_dir=str(tmp_path / "empty")))
    assert store.list() == []


# --- running -------------------------------------------------------------------------------------


@pytest.mark.parametrize("learner", ["primitives", "primitives2", "direct", "direct-observed"])
def test_each_learner_plays_its_games_and_checkpoints(store: SessionStore, learner: str) -> None:
    sid = new_session(store, config(learner, games=3))
    seen = []
    row = run_session(store, sid, owner="test:1", on_game=seen.append)
    assert (row.state, row.reason, row.games_done, row.owner) == ("done", None, 3, None)
    assert [g.game for g in store.games(sid)] == [0, 1, 2] and seen == store.games(sid)
    assert store.checkpoint(sid).games == 3  # every 2 games and at the end
    game, path = store.last_game(sid)
    assert game == 2 and path["t"].dtype == np.float32


@pytest.mark.parametrize("learner", ["primitives", "direct"])
def test_a_session_resumed_after_a_failure_ends_as_an_uninterrupted_one(
    store: SessionStore, learner: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    straight = new_session(store, config(learner, games=6))
    run_session(store, straight)
    broken = new_session(store, config(learner, games=6))
    real = runner.make_learner
    monkeypatch.setattr(runner, "make_learner", lambda cfg, ids: Failing(real(cfg, ids), at=3))
    with pytest.raises(RuntimeError, match="caught fire"):
        run_session(store, broken)
    row = store.get(broken)
    assert (row.state, row.reason, row.games_done) == ("failed", "RuntimeError: the board caught fire", 3)
    assert store.checkpoint(broken).games == 2  # game 2 is replayed from the checkpoint after game 2
    monkeypatch.setattr(runner, "make_learner", real)
    assert run_session(store, broken).state == "done"
    assert results(store, broken) == results(store, straight)
    a, b = store.checkpoint(straight), store.checkpoint(broken)
    assert a.games == b.games == 6 and a.arrays.keys() == b.arrays.keys()
    for k in a.arrays:
        np.testing.assert_array_equal(a.arrays[k], b.arrays[k], err_msg=k)


def test_paused_then_resumed_equals_uninterrupted(store: SessionStore) -> None:
    straight = new_session(store, config(games=6))
    run_session(store, straight)
    sid = new_session(store, config(games=6))
    done: list = []
    row = run_session(store, sid, on_game=done.append, should_pause=lambda: len(done) == 3)
    assert (row.state, row.games_done, store.checkpoint(sid).games) == ("paused", 3, 3)
    row = run_session(store, sid)
    assert (row.state, row.games_done) == ("done", 6)
    assert results(store, sid) == results(store, straight)


@pytest.mark.parametrize(("what", "state", "reason"), [("pause", "paused", None), ("stop", "done", "stopped")])
def test_a_request_made_during_a_game_is_obeyed_after_it(
    store: SessionStore, tmp_path: Path, what: str, state: str, reason: str | None, monkeypatch: pytest.MonkeyPatch
) -> None:
    sid = new_session(store, config(games=4))
    other = SessionStore(store.path)  # another process's view, e.g. the server's
    real = runner.make_learner

    class Asking(Failing):
        def play(self, game: int):
            if game == 1:
                other.request(sid, what)  # while the game is under way
            return self.real.play(game)

    monkeypatch.setattr(runner, "make_learner", lambda cfg, ids: Asking(real(cfg, ids), at=-1))
    row = run_session(store, sid)
    assert (row.state, row.reason, row.games_done, row.request) == (state, reason, 2, None)
    assert store.checkpoint(sid).games == 2
    other.close()


@pytest.mark.parametrize(
    ("interruption", "reason"), [(KeyboardInterrupt, "interrupted (Ctrl-C)"), (Terminated, "terminated (SIGTERM)")]
)
def test_ctrl_c_or_sigterm_pauses_the_session_and_says_which(
    store: SessionStore, monkeypatch: pytest.MonkeyPatch, interruption: type[KeyboardInterrupt], reason: str
) -> None:
    sid = new_session(store, config(games=4))
    real = runner.make_learner

    class Interrupted(Failing):
        def play(self, game: int):
            if game == 1:
                raise interruption
            return self.real.play(game)

    monkeypatch.setattr(runner, "make_learner", lambda cfg, ids: Interrupted(real(cfg, ids), at=-1))
    with pytest.raises(interruption):
        run_session(store, sid)
    row = store.get(sid)
    assert (row.state, row.games_done, row.reason) == ("paused", 1, reason)


def test_a_done_or_running_session_is_refused(store: SessionStore) -> None:
    sid = new_session(store, config(games=1))
    assert store.claim(sid, "elsewhere:7")
    with pytest.raises(SessionDatabaseError, match="running by elsewhere:7"):
        run_session(store, sid)
    store.set_state(sid, "paused")
    run_session(store, sid)
    with pytest.raises(SessionDatabaseError, match="is done"):
        run_session(store, sid)


def test_the_worker_job_runs_a_session_by_database_path(store: SessionStore) -> None:
    sid = new_session(store, config(games=2))
    assert run_session_job((str(store.path), sid)) == "done"
    assert store.get(sid).games_done == 2


# --- the practised player ------------------------------------------------------------------------


def test_the_practised_agent_plays_a_game(store: SessionStore) -> None:
    sid = new_session(store, config(games=2))
    run_session(store, sid)
    agent = practised_agent(store, sid)
    assert isinstance(agent, PrimitiveAgent) and agent.practice.learning is False
    assert agent.practice.updates > 0  # the checkpoint's learner
    game = run_game(agent.maze, agent, seed=1, rules=GameRules(max_game_seconds=120))
    assert game.steps > 0
    positions, scales = experience_scales(store, sid)
    assert positions.shape == (len(agent.memory), 2) and np.any(scales != 1.0)


def test_the_practised_direct_learner_is_its_greedy_table(store: SessionStore) -> None:
    sid = new_session(store, config("direct", games=2))
    run_session(store, sid)
    policy = practised_agent(store, sid)
    assert isinstance(policy, GreedyTablePolicy)
    assert policy.table.cells == len(store.checkpoint(sid).arrays["keys"])
    game = run_game(load_maze(MAZE), policy, rules=GameRules(max_game_seconds=5))
    assert game.steps > 0
    assert experience_scales(store, sid) is None


def test_a_runner_that_lost_its_session_stops_without_touching_it(
    store: SessionStore, monkeypatch: pytest.MonkeyPatch
) -> None:
    sid = new_session(store, config(games=4, checkpoint_every=3))
    other = SessionStore(store.path)
    real = runner.make_learner

    class Lost(Failing):
        def play(self, game: int):
            if game == 1:  # e.g. the service took this worker for dead and marked the session failed
                other.set_state(sid, "failed", "the worker stopped unexpectedly")
            return self.real.play(game)

    monkeypatch.setattr(runner, "make_learner", lambda cfg, ids: Lost(real(cfg, ids), at=-1))
    row = run_session(store, sid, owner="me:1")
    assert (row.state, row.reason, row.games_done) == ("failed", "the worker stopped unexpectedly", 2)
    assert store.checkpoint(sid) is None  # no closing checkpoint of a session that is no longer ours
    other.close()


# --- checkpoints that do not fit their session (a hand-edited or tampered database) ---------------------


def _tamper(store: SessionStore, sql: str, *args) -> None:
    import sqlite3

    with sqlite3.connect(store.path) as db:
        db.execute(sql, args)


def test_a_checkpoint_made_for_other_settings_is_refused(store: SessionStore) -> None:
    sid = new_session(store, config("direct", games=4))
    run_session(store, sid, should_pause=lambda: store.get(sid).games_done >= 2)
    assert store.checkpoint(sid).meta["made_for"]["maze"] == MAZE
    text = store.get(sid).config.model_copy(update={"maze": "brio-medium"}).model_dump_json()
    _tamper(store, "UPDATE sessions SET config = ? WHERE id = ?", text, sid)
    with pytest.raises(SessionDatabaseError, match=r"made for other settings than the session's \(maze changed\)"):
        practised_agent(store, sid)
    with pytest.raises(SessionDatabaseError, match="maze changed"):
        run_session(store, sid)
    row = store.get(sid)
    assert row.state == "failed" and "maze changed" in row.reason and row.games_done == 2  # nothing lost


def test_a_checkpoint_claiming_more_games_than_asked_or_recorded_is_refused(store: SessionStore) -> None:
    sid = new_session(store, config("direct", games=4))
    run_session(store, sid, should_pause=lambda: store.get(sid).games_done >= 2)
    _tamper(store, "UPDATE checkpoints SET games = 99 WHERE session = ?", sid)
    with pytest.raises(SessionDatabaseError, match="claims 99 games, but the session asks for 4 and has recorded 2"):
        run_session(store, sid)
    assert store.get(sid).state == "failed"  # not done: its games are not all played
