"""The practice service: queued sessions run in spawned workers, at most max_running at once, oldest first;
a killed worker leaves its session failed with the exit code and its games, and resume finishes it; stop()
pauses (or kills and marks paused); a second service on the file refuses; sessions left running by a
process that is gone are failed, so nothing stays "running" forever. Tiny: brio-easy, a few fast games."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from labyrinth_core.errors import LabyrinthError
from labyrinth_core.sessions.config import session_config
from labyrinth_core.sessions.errors import SessionDatabaseError
from labyrinth_core.sessions.runner import new_session, run_session
from labyrinth_core.sessions.service import (
    STOPPED_REASON,
    PracticeService,
    QueueFullError,
    default_max_running,
    mark_orphans,
)
from labyrinth_core.sessions.store import SessionRow, SessionStore

TIMEOUT = 90.0  # generous: the machine is shared; a healthy run takes seconds


def _config(games: int, seed: int = 0):
    return session_config(maze="brio-easy", demos=1, games=games, seed=seed, checkpoint_every=2)


def _broken_worker(spec: tuple[str, int]) -> str:
    raise RuntimeError(f"cannot run session {spec[1]}")


@pytest.fixture
def db(tmp_path: Path) -> Path:
    return tmp_path / "sessions.sqlite"


@pytest.fixture
def services(db: Path) -> Iterator[Callable[..., PracticeService]]:
    """Make services on `db` (poll fast); every one is stopped at the end, whatever the test did."""
    made: list[PracticeService] = []

    def make(**kwargs) -> PracticeService:
        service = PracticeService(db, poll_seconds=0.05, **kwargs)
        made.append(service)
        return service

    yield make
    for service in made:
        service.stop(timeout=0)


def _row(db: Path, sid: int) -> SessionRow:
    with SessionStore(db) as store:
        return store.get(sid)


def _until(db: Path, sid: int, ok: Callable[[SessionRow], bool], what: str) -> SessionRow:
    deadline = time.monotonic() + TIMEOUT
    while True:
        row = _row(db, sid)
        if ok(row):
            return row
        assert time.monotonic() < deadline, f"session {sid} never became {what}: {row}"
        time.sleep(0.05)


def _times(db: Path, sid: int) -> list[float]:
    with SessionStore(db) as store:
        return [g.time for g in store.games(sid)]


def test_a_second_service_on_the_same_file_refuses(db: Path, services) -> None:
    first, second = services(max_running=1), services(max_running=1)
    first.start()
    with pytest.raises(SessionDatabaseError, match=f"another labyrinth server \\(pid {os.getpid()}\\) uses {db}"):
        second.start()
    first.stop()
    second.start()  # the lock went with the first
    assert second.running
    assert default_max_running() == max(1, (os.cpu_count() or 2) - 1)
    with pytest.raises(LabyrinthError, match="at least 1"):
        PracticeService(db, max_running=0)


def test_a_bad_session_is_refused_before_anything_is_queued(db: Path, services) -> None:
    service = services()
    with pytest.raises(LabyrinthError, match="asked for 60 demonstrations"):
        service.submit(session_config(maze="brio-easy", demos=60, games=2))
    with pytest.raises(LabyrinthError, match="the maze does not load"):
        service.submit(session_config(maze="no-such-maze", demos=1, games=2))
    assert service.sessions() == []


def test_queued_sessions_run_oldest_first_never_more_than_max_running(db: Path, services) -> None:
    service = services(max_running=1)
    first, second = service.submit(_config(3)), service.submit(_config(3, seed=1))
    paused = service.submit(_config(3, seed=2))
    assert service.pause(paused).state == "paused"  # queued: paused at once, never launched
    assert [service.queue_position(s) for s in (first, second, paused)] == [1, 2, None]
    service.start()
    seen_running: set[tuple[int, ...]] = set()
    deadline = time.monotonic() + TIMEOUT
    while _row(db, second).state != "done":
        rows = service.sessions()
        seen_running.add(tuple(r.id for r in rows if r.state == "running"))
        assert time.monotonic() < deadline, rows
        time.sleep(0.02)
    assert seen_running <= {(), (first,), (second,)}  # one at a time: the first, then the second
    assert _row(db, first).state == "done" and _row(db, first).games_done == 3
    assert _row(db, second).games_done == 3
    assert _row(db, paused).state == "paused" and _row(db, paused).games_done == 0
    assert service.queue_position(first) is None


def test_a_killed_worker_fails_its_session_and_resume_finishes_every_game(db: Path, services) -> None:
    games = 12
    service = services(max_running=1)
    sid = service.submit(_config(games))
    service.start()
    _until(db, sid, lambda r: r.games_done >= 3, "3 games in")
    job = service.job(sid)
    assert job is not None and _row(db, sid).owner == f"{socket.gethostname()}:{job.pid}"
    os.kill(job.pid, signal.SIGKILL)
    row = _until(db, sid, lambda r: r.state != "running", "no longer running")
    assert row.state == "failed" and row.reason == "the worker stopped unexpectedly (exit code -9)"
    kept = row.games_done
    assert 3 <= kept < games and len(_times(db, sid)) == kept  # the finished games are kept

    service.resume(sid)
    row = _until(db, sid, lambda r: r.state == "done", "done")
    assert row.games_done == games == len(_times(db, sid)) and row.reason is None


def test_a_worker_that_fails_before_claiming_fails_its_session_once(db: Path, services) -> None:
    service = services(max_running=1, work=_broken_worker)
    sid = service.submit(_config(2))
    service.start()
    row = _until(db, sid, lambda r: r.state != "queued", "out of the queue")
    assert row.state == "failed" and row.reason == f"RuntimeError: cannot run session {sid}"
    time.sleep(0.3)
    assert service.job(sid) is None and _row(db, sid).state == "failed"  # not launched again and again


def test_stop_pauses_running_sessions_and_a_new_server_resumes_them(db: Path, services) -> None:
    games = 16
    service = services(max_running=1)
    sid = service.submit(_config(games))
    service.start()
    _until(db, sid, lambda r: r.games_done >= 2, "2 games in")
    service.stop(timeout=30)  # asked to pause: it does after its game, checkpointed
    row = _row(db, sid)
    assert row.state == "paused" and row.reason is None and 2 <= row.games_done < games
    assert not service.running

    again = services(max_running=1)
    again.start()  # a paused session waits for a person: nothing runs by itself
    time.sleep(0.3)
    assert _row(db, sid).state == "paused"
    again.resume(sid)
    done_before = _row(db, sid).games_done
    _until(db, sid, lambda r: r.state == "running" and r.games_done > done_before, "running again")
    again.stop(timeout=0)  # no time to pause: killed, marked paused
    row = _row(db, sid)
    assert row.state == "paused" and row.reason == STOPPED_REASON and row.owner is None

    with SessionStore(db) as store:  # from its newest checkpoint, here (as `practice resume` does)
        row = run_session(store, sid)
    assert row.state == "done" and row.games_done == games == len(_times(db, sid))


def _dead_pid() -> int:
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    return child.pid


def test_a_session_whose_owner_is_gone_is_failed_when_the_service_starts_or_lists(db: Path, services) -> None:
    with SessionStore(db) as store:
        gone = store.create(_config(2), ["teacher-0-000"], None)
        elsewhere = store.create(_config(2), ["teacher-0-000"], None)
        later = store.create(_config(2), ["teacher-0-000"], None)
        pid = _dead_pid()
        assert store.claim(gone, f"{socket.gethostname()}:{pid}")
        assert store.claim(elsewhere, "another-host.example:1")
    service = services(max_running=1)
    service.start()
    row = _row(db, gone)
    assert row.state == "failed" and row.reason == f"interrupted: process {pid} is gone"
    assert _row(db, elsewhere).state == "running"  # another machine's process: not ours to judge
    service.stop()
    with SessionStore(db) as store:
        assert store.claim(later, f"{socket.gethostname()}:{pid}")
        rows = {r.id: r for r in mark_orphans(store)}  # what `practice list` and service.sessions() call
    assert rows[later].state == "failed" and rows[later].reason == f"interrupted: process {pid} is gone"


def test_the_queue_holds_at_most_its_limit_and_never_the_same_session_twice(db: Path, services) -> None:
    service = services(max_running=1, max_queued=3)
    ids = [service.submit(_config(2, seed=s)) for s in range(3)]
    with pytest.raises(QueueFullError, match=r"the queue is full: 3 sessions are waiting \(at most 3\)"):
        service.submit(_config(2, seed=3))
    service.pause(ids[0])
    with pytest.raises(QueueFullError, match=f"session {ids[1]} with the same settings is already queued"):
        service.submit(_config(2, seed=1))
    fourth = service.submit(_config(2, seed=3))  # the pause made room
    with pytest.raises(QueueFullError, match="the queue is full"):
        service.resume(ids[0])
    assert [r.state for r in service.sessions()] == ["paused", "queued", "queued", "queued"]
    assert service.resume(ids[1]).state == "queued"  # already queued: resuming it takes no room
    assert fourth == ids[-1] + 1


def test_a_restart_runs_no_more_queued_sessions_than_the_limit(db: Path, services) -> None:
    with SessionStore(db) as store:  # a database filled before the limit (or by a server with a larger one)
        ids = [new_session(store, _config(2, seed=s)) for s in range(5)]
    service = services(max_running=1, max_queued=2, work=_broken_worker)
    service.start()
    rows = {r.id: r for r in service.sessions()}
    assert [rows[i].state for i in ids[2:]] == ["paused"] * 3
    assert all("over its limit of 2 sessions" in rows[i].reason for i in ids[2:])
    assert {rows[i].state for i in ids[:2]} <= {"queued", "running", "failed"}
