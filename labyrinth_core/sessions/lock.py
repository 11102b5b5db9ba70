"""One server per sessions database: a second one refuses, in words, rather than running the same queue twice.

`fcntl.flock` on "<db>.server.lock" (beside the database), holding the owner's pid for the
message. The kernel drops a flock when its process dies, however it dies, so a lock file left
by a killed server never blocks the next one; the file itself is left in place (deleting it
would race with a server opening it). The descriptor is close-on-exec, so a spawned worker never
inherits the lock. The CLI never takes it: it shares the file with a server through SQLite.
"""

from __future__ import annotations

import fcntl
import os
from pathlib import Path
from typing import Self

from ..errors import one_line
from .errors import SessionDatabaseError


def server_lock_path(db_path: Path | str) -> Path:
    """The lock file of the database at `db_path`."""
    db_path = Path(db_path)
    return db_path.with_name(db_path.name + ".server.lock")


class ServerLock:
    """Held while a server runs on `db_path`; `acquire` raises SessionDatabaseError if another holds it."""

    def __init__(self, db_path: Path | str) -> None:
        self.db_path = Path(db_path)
        self.path = server_lock_path(self.db_path)
        self._fd: int | None = None

    @property
    def held(self) -> bool:
        return self._fd is not None

    def acquire(self) -> None:
        if self._fd is not None:
            return
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
        except OSError as exc:
            raise SessionDatabaseError(f"{self.path}: cannot make the server lock ({one_line(exc)})") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = _read_pid(fd)
            os.close(fd)
            raise SessionDatabaseError(
                f"another labyrinth server (pid {holder}) uses {self.db_path}: stop it, "
                "or give --sessions-db another file"
            ) from None
        except OSError as exc:
            os.close(fd)
            raise SessionDatabaseError(f"{self.path}: cannot lock it ({one_line(exc)})") from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        self._fd = fd

    def release(self) -> None:
        if self._fd is None:
            return
        fd, self._fd = self._fd, None
        try:
            os.ftruncate(fd, 0)  # no stale pid for a reader to name
        except OSError:
            pass
        os.close(fd)  # closing the last descriptor drops the flock

    def __enter__(self) -> Self:
        self.acquire()
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()


def _read_pid(fd: int) -> str:
    """The holder's pid as written in the lock file ("unknown" while it is still being written)."""
    try:
        text = os.pread(fd, 32, 0).decode("ascii", "replace").strip()
    except OSError:
        return "unknown"
    return text if text.isdigit() else "unknown"
