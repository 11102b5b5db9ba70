"""The server's session hub: it lists every session of the database, tells its subscribers what
changed, runs sessions in worker processes, refuses a second server on one file, and pauses the
running sessions when it stops (the next hub on the file lists them with their games)."""

from __future__ import annotations

import socket
import threading
import time
from pathlib import Path

import pytest

from app.sessions import SessionHub
from labyrinth_core.sessions.config import session_config
from labyrinth_core.sessions.runner import new_session
from labyrinth_core.sessions.store import GameRow, SessionDatabaseError, SessionStore
from tools.browser import wait_for

SMALL_MAZE = "spiral"  # primitive games there take about 0.1 s of work


def game(i: int, t: float = 30.0, falls: int = 0) -> GameRow:
    return GameRow(game=i, time=t, completed=True, hole_falls=falls, resets=0, primitives=4, wall_s=0.1)


def queued(db: Path, n: int = 2) -> list[int]:
    with SessionStore(db) as store:
        return [new_session(store, session_config(maze=SMALL_MAZE, demos=2, games=3, seed=s)) for s in range(n)]


def test_poll_lists_sessions_and_tells_only_what_changed(tmp_path):
    db = tmp_path / "s.sqlite"
    a, b = queued(db)
    hub = SessionHub(db)  # not started: nothing runs, the hub only reads
    heard: list[set[int]] = []
    unsubscribe = hub.subscribe(heard.append)
    assert hub.poll() == {a, b} and heard == [{a, b}]
    assert [r.id for r in hub.rows()] == [a, b] and hub.row(a).state == "queued"
    assert hub.poll() == set() and len(heard) == 1  # nothing changed: nobody is told
    store = SessionStore(db)
    store.request(a, "pause")
    assert hub.poll() == {a} and hub.row(a).state == "paused"
    assert store.claim(b, "elsewhere:1") and hub.poll() == {b}
    store.record_game(b, game(0, 41.5, falls=2))
    assert hub.poll() == {b} and hub.row(b).games_done == 1
    assert [(g.game, g.time, g.hole_falls) for g in hub.games(b)] == [(0, 41.5, 2)]
    assert hub.games(b, since=1) == []
    unsubscribe()
    store.set_state(b, "paused")
    assert hub.poll() == {b} and len(heard) == 4  # unsubscribed: no longer told


def test_a_session_left_running_by_a_dead_process_is_marked_failed(tmp_path):
    db = tmp_path / "s.sqlite"
    (sid,) = queued(db, 1)
    store = SessionStore(db)
    dead = 2**22 + 12345  # above Linux's default pid_max: no such process
    assert store.claim(sid, f"{socket.gethostname()}:{dead}")
    hub = SessionHub(db)
    hub.poll()
    row = hub.row(sid)
    assert row.state == "failed" and str(dead) in row.reason


def test_each_thread_gets_its_own_store(tmp_path):
    hub = SessionHub(tmp_path / "s.sqlite")
    stores: list[SessionStore] = []
    worker = threading.Thread(target=lambda: stores.append(hub.store()))
    worker.start()
    worker.join()
    assert hub.store() is hub.store() and stores[0] is not hub.store()


def test_a_corrupt_database_fails_at_start_and_leaves_the_file_free(tmp_path):
    db = tmp_path / "s.sqlite"
    db.write_bytes(b"this is not an SQLite database, just text" * 100)
    hub = SessionHub(db)
    with pytest.raises(SessionDatabaseError, match="s.sqlite"):
        hub.start()
    db.unlink()
    again = SessionHub(db)  # the lock was let go: a hub on the repaired file starts
    again.start()
    again.stop()


def test_the_hub_runs_sessions_refuses_a_second_server_and_pauses_on_stop(tmp_path):
    db = tmp_path / "s.sqlite"
    hub = SessionHub(db, max_running=1, poll_seconds=0.2)
    hub.start()
    try:
        with pytest.raises(SessionDatabaseError, match="another labyrinth server .* uses .*s.sqlite"):
            SessionHub(db).start()
        heard: list[set[int]] = []
        hub.subscribe(heard.append)
        # the direct learner's games take seconds: it is still going when the server stops
        long = hub.service.submit(session_config(maze=SMALL_MAZE, learner="direct", demos=2, games=50))
        short = hub.service.submit(session_config(maze=SMALL_MAZE, demos=2, games=3))
        wait_for(
            lambda: hub.row(short) is not None and hub.row(long).state == "running", 30, "the first session to run"
        )  # (a poll between the two submissions knows only the first)
        assert hub.row(short).state == "queued" and hub.service.queue_position(short) == 1  # one runs at a time
        assert any(long in ids for ids in heard)
        wait_for(lambda: hub.row(long).games_done >= 1, 40, "a game of the long session")
        hub.service.pause(long)  # after its game: the slot goes to the next in line
        wait_for(lambda: hub.row(short).state == "done", 40, "the short session to run and finish")
        assert hub.row(long).state == "paused" and hub.row(short).games_done == 3
        assert [g.game for g in hub.games(short)] == [0, 1, 2]
        hub.service.resume(long)
        wait_for(lambda: hub.row(long).state == "running", 30, "the long session to run again")
    finally:
        t0 = time.monotonic()
        hub.stop()
        stop_s = time.monotonic() - t0
    assert stop_s < 15
    after = SessionHub(db)
    after.start()  # the lock is free again
    try:
        row = after.row(long)
        assert row.state == "paused" and 1 <= row.games_done < 50
        assert len(after.games(long)) == row.games_done
    finally:
        after.stop()


# --- `labyrinth serve` and its sessions ---------------------------------------------------------
def test_serve_flags_choose_the_database_and_the_slots(tmp_path):
    from app.config import config_from_args
    from labyrinth_core.cli.main import build_parser
    from labyrinth_core.errors import LabyrinthError

    def config(*flags: str):
        return config_from_args(build_parser().parse_args(["serve", "--port", "0", *flags]))

    c = config("--sessions-db", str(tmp_path / "s.sqlite"), "--max-sessions", "3", "--ray-address", "auto")
    assert (c.sessions_db, c.max_sessions, c.ray_address) == (tmp_path / "s.sqlite", 3, "auto")
    assert config().sessions_db is None  # the hub takes runs/sessions.sqlite
    with pytest.raises(LabyrinthError, match="--max-sessions must be at least 1, got 0"):
        config("--max-sessions", "0")
    with pytest.raises(LabyrinthError, match="is a folder"):
        config("--sessions-db", str(tmp_path))


def test_a_second_server_on_the_same_database_refuses_in_one_line(tmp_path):
    from tests.app.test_serve import read_url, start

    first = start(tmp_path)  # (--sessions-db tmp_path/sessions.sqlite)
    try:
        read_url(first)
        second = start(tmp_path)
        out, err = second.communicate(timeout=60)
        assert second.returncode == 2, (out, err)
        lines = err.strip().splitlines()
        assert len(lines) == 1 and "another labyrinth server" in lines[0] and "sessions.sqlite" in lines[0], err
        assert first.poll() is None  # the first one goes on
    finally:
        first.terminate()
        first.communicate(timeout=30)
    assert first.returncode == 0
