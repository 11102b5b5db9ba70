"""ServerLock: a second server on one database refuses, naming the first one's pid; a dead holder never blocks."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from labyrinth_core.sessions.errors import SessionDatabaseError
from labyrinth_core.sessions.lock import ServerLock, server_lock_path

ROOT = Path(__file__).resolve().parents[2]


def refusal(pid: int, db: Path) -> str:
    return f"^another labyrinth server \\(pid {pid}\\) uses {db}: stop it, or give --sessions-db another file$"


def test_the_lock_file_sits_beside_the_database(tmp_path):
    assert server_lock_path(tmp_path / "runs" / "sessions.sqlite") == tmp_path / "runs" / "sessions.sqlite.server.lock"


def test_a_second_lock_on_one_database_refuses_naming_the_holder(tmp_path):
    db = tmp_path / "runs" / "sessions.sqlite"
    with ServerLock(db) as first:
        assert first.held
        assert first.path.read_text().strip() == str(os.getpid())
        second = ServerLock(db)
        with pytest.raises(SessionDatabaseError, match=refusal(os.getpid(), db)):
            second.acquire()
        assert not second.held
        with ServerLock(tmp_path / "other.sqlite"):  # another database: no conflict
            pass
    with ServerLock(db) as again:  # released on exit
        assert again.held


def test_released_on_an_exception_too(tmp_path):
    db = tmp_path / "s.sqlite"
    with pytest.raises(RuntimeError), ServerLock(db):
        raise RuntimeError("the server failed")
    ServerLock(db).acquire()


def test_a_stale_lock_file_does_not_block(tmp_path):
    db = tmp_path / "s.sqlite"
    server_lock_path(db).write_text("999999\n")  # left by a server that was killed
    with ServerLock(db) as lock:
        assert lock.path.read_text().strip() == str(os.getpid())


def test_the_lock_is_not_inherited_by_a_worker(tmp_path):
    with ServerLock(tmp_path / "s.sqlite") as lock:
        assert lock._fd is not None and not os.get_inheritable(lock._fd)


def test_a_killed_server_frees_the_database(tmp_path):
    db = tmp_path / "s.sqlite"
    code = (
        "import sys, time; from labyrinth_core.sessions.lock import ServerLock; "
        f"ServerLock({str(db)!r}).acquire(); print('held', flush=True); time.sleep(60)"
    )
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    child = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True, env=env)
    try:
        assert child.stdout.readline().strip() == "held"
        with pytest.raises(SessionDatabaseError, match=refusal(child.pid, db)):
            ServerLock(db).acquire()
    finally:
        child.kill()
        child.wait(timeout=10)
    with ServerLock(db) as lock:  # the kernel dropped the dead process's flock
        assert lock.held
