"""The learning service: queued practice sessions run in worker jobs, at most `max_running` at once.

One service per database file (it holds the file's ServerLock while started). A thread polls the
store: it notices finished and dead jobs, then launches the oldest queued sessions into the free
slots, each one job running `run_session_job((db_path, sid))` on the executor (a "spawn" process
by default, or a Ray task). The workers write their games and checkpoints to the database
themselves; the service only decides what runs, and settles what the workers could not say:

- a worker that died (killed, crashed) leaves its session "running": the service marks it failed
  with the worker's exit code, its finished games and newest checkpoint kept for `resume`;
- `stop()` asks each running session to pause after its game, waits, then kills the rest and marks
  them paused ("interrupted: the server stopped"); they resume from their newest checkpoint;
- a session whose owner process is gone (this host, a dead pid: a killed `practice start`, a
  server that crashed) is marked failed when the service starts or lists, so that nothing
  stays "running" forever.

The command line's `practice start/resume` run sessions in their own process without the service
(and without its lock); the atomic claim in the store keeps one runner per session.
"""

from __future__ import annotations

import logging
import os
import socket
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Literal

from ..errors import LabyrinthError, one_line
from ..experiments.executors import Job, LocalExecutor, RayExecutor, make_executor
from .config import SessionConfig
from .errors import SessionDatabaseError
from .lock import ServerLock
from .runner import new_session, run_session_job
from .store import SessionRow, SessionStore

log = logging.getLogger(__name__)

STOPPED_REASON = "interrupted: the server stopped"
ENDED_REASON = "the worker ended without finishing the session"
DEFAULT_MAX_QUEUED = 8  # a page can click Start as fast as it likes: the queue, not the clicks, sets the work
OVERFLOW_REASON = "paused: the queue was over its limit of {limit} sessions when the server started; Resume queues it"
Work = Callable[[tuple[str, int]], str]


def default_max_running() -> int:
    """Every core but one for practice (the server's own thread keeps one), at least one."""
    return max(1, (os.cpu_count() or 2) - 1)


def owner_of(pid: int, host: str | None = None) -> str:
    """The owner string a session's runner writes: "host:pid"."""
    return f"{host or socket.gethostname()}:{pid}"


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process: it exists
        return True
    return True


def gone_owner(owner: str | None) -> int | None:
    """The pid of `owner` if it names a process of this host that no longer exists; None if it lives,
    is on another host (a Ray worker elsewhere) or cannot be read."""
    if not owner:
        return None
    host, _, pid = owner.rpartition(":")
    if host != socket.gethostname() or not pid.isdigit():
        return None
    return None if _alive(int(pid)) else int(pid)


def mark_orphans(store: SessionStore, skip: set[int] | frozenset[int] = frozenset()) -> list[SessionRow]:
    """Every session that loads, after marking failed each "running" one whose owner process is gone
    (`skip`: sessions whose jobs the caller watches itself). Unreadable ones are the caller's to name
    (`store.scan()`), not logged here: the command line says each once, in its own words."""
    rows = store.scan().rows
    for i, row in enumerate(rows):
        if row.state != "running" or row.id in skip:
            continue
        pid = gone_owner(row.owner)
        # if_owner: a session claimed again since the list was read is left alone
        if pid is not None and store.set_state(
            row.id, "failed", f"interrupted: process {pid} is gone", if_owner=row.owner
        ):
            rows[i] = store.get(row.id)
    return rows


class QueueFullError(LabyrinthError):
    """A session was not queued: the queue is at its limit, or an identical session is already waiting."""


class PracticeService:
    """Runs the database's queued sessions in worker jobs (at most `max_queued` waiting at once). Thread-safe: its methods may be called from
    any thread (each call opens its own store; the service's thread has its own)."""

    def __init__(
        self,
        db_path: Path | str,
        max_running: int | None = None,
        executor: str = "local",
        ray_address: str | None = None,
        poll_seconds: float = 0.5,
        work: Work | None = None,
        max_queued: int = DEFAULT_MAX_QUEUED,
    ) -> None:
        if max_running is not None and max_running < 1:
            raise LabyrinthError(f"at most how many sessions run at once must be at least 1, got {max_running}")
        if max_queued < 1:
            raise LabyrinthError(f"at most how many sessions wait in the queue must be at least 1, got {max_queued}")
        self.max_queued = max_queued
        self.db_path = Path(db_path)
        self.max_running = max_running or default_max_running()
        self.poll_seconds = poll_seconds
        self._executor: LocalExecutor | RayExecutor = make_executor(executor, self.max_running, ray_address)
        self._work: Work = work or run_session_job  # tests give a small worker of their own
        self._jobs: dict[int, Job] = {}
        self._lock = threading.RLock()  # guards _jobs: the thread and the callers' methods both change it
        self._wake = threading.Event()
        self._stopping = threading.Event()
        self._thread: threading.Thread | None = None
        self._server_lock: ServerLock | None = None
        self.error: str | None = None  # the last problem the service's thread met (None: all well)

    # -- life -----------------------------------------------------------------------------
    def start(self) -> None:
        """Take the database's server lock (a second service on the file refuses), settle the sessions
        left running by processes that are gone, and start launching queued sessions."""
        if self._thread is not None:
            raise LabyrinthError("the practice service is already started")
        lock = ServerLock(self.db_path)
        lock.acquire()
        try:
            with self._store() as store:
                self._trim_queue(mark_orphans(store), store)
        except BaseException:
            lock.release()
            raise
        self._server_lock = lock
        self._stopping.clear()
        self._thread = threading.Thread(target=self._loop, name="practice-service", daemon=True)
        self._thread.start()

    def stop(self, timeout: float = 10.0) -> None:
        """Ask every running session to pause after its game, wait up to `timeout` seconds, kill what is
        left (paused, "interrupted: the server stopped": it resumes from its newest checkpoint), release
        the lock. Queued sessions stay queued for the next start."""
        if self._thread is None:
            return
        self._stopping.set()
        self._wake.set()
        self._thread.join()
        self._thread = None
        try:
            with self._lock, self._store() as store:
                self._wind_down(store, timeout)
        finally:
            self._executor.close()
            if self._server_lock is not None:
                self._server_lock.release()
                self._server_lock = None

    def _wind_down(self, store: SessionStore, timeout: float) -> None:
        for sid, job in list(self._jobs.items()):
            row = store.get(sid)
            if row.state == "running" and self._owns(row, job):
                store.request(sid, "pause")
            elif not job.done():  # launched but not yet claimed (or claimed by another process): end it now
                self._cancel(store, sid, job, "paused", STOPPED_REASON)
        deadline = time.monotonic() + timeout
        while any(not job.done() for job in self._jobs.values()) and time.monotonic() < deadline:
            time.sleep(0.05)
        for sid, job in list(self._jobs.items()):
            if job.done():
                self._settle(store, sid, job)
            else:
                self._cancel(store, sid, job, "paused", STOPPED_REASON)
        self._jobs.clear()

    @property
    def running(self) -> bool:
        """The service's thread is started."""
        return self._thread is not None

    # -- requests -------------------------------------------------------------------------
    def submit(self, config: SessionConfig) -> int:
        """Queue a new session (its maze and demonstrations checked first: a LabyrinthError and nothing
        queued if they do not fit); the service starts it when a slot is free. QueueFullError, and nothing
        queued, if `max_queued` sessions already wait or an identical session is queued or running."""
        with self._lock, self._store() as store:
            rows = store.scan().rows
            twin = next((r for r in rows if r.state in ("queued", "running") and r.config == config), None)
            if twin is not None:
                raise QueueFullError(f"session {twin.id} with the same settings is already {twin.state}")
            self._check_room(rows)
            sid = new_session(store, config)
        self._wake.set()
        return sid

    def pause(self, sid: int) -> SessionRow:
        """A running session pauses after its game (checkpointed); a queued one is paused at once."""
        return self._request(sid, "pause")

    def stop_session(self, sid: int) -> SessionRow:
        """A session ends for good (done, "stopped"): a running one after its game."""
        return self._request(sid, "stop")

    def resume(self, sid: int) -> SessionRow:
        """Queue a paused or failed session again; it goes on from its newest checkpoint."""
        with self._lock, self._store() as store:
            if store.get(sid).state != "queued":
                self._check_room(store.scan().rows)
            row = store.requeue(sid)
        self._wake.set()
        return row

    def _check_room(self, rows: list[SessionRow]) -> None:
        waiting = sum(r.state == "queued" for r in rows)
        if waiting >= self.max_queued:
            raise QueueFullError(
                f"the queue is full: {waiting} sessions are waiting (at most {self.max_queued}); "
                "pause or stop one, or wait until one starts"
            )

    def _trim_queue(self, rows: list[SessionRow], store: SessionStore) -> None:
        """Pause the newest queued sessions beyond `max_queued` (a database filled before the limit, or by
        another server with a larger one): a restart runs no more than the limit; Resume brings them back."""
        queued = [r.id for r in rows if r.state == "queued"]
        for sid in queued[self.max_queued :]:
            store.set_state(sid, "paused", OVERFLOW_REASON.format(limit=self.max_queued))

    def _request(self, sid: int, what: Literal["pause", "stop"]) -> SessionRow:
        with self._lock, self._store() as store:
            job = self._jobs.get(sid)
            if job is not None and store.get(sid).state == "queued":
                # its worker has not claimed it yet: a paused session is claimable, so the worker would run it
                state, reason = ("paused", None) if what == "pause" else ("done", "stopped")
                if self._cancel(store, sid, job, state, reason):
                    return store.get(sid)
            return store.request(sid, what)

    # -- what the page shows ----------------------------------------------------------------
    def sessions(self) -> list[SessionRow]:
        """Every session by id (those left running by a process that is gone are marked failed first)."""
        with self._lock, self._store() as store:
            return mark_orphans(store, skip=set(self._jobs))

    def queue_position(self, sid: int) -> int | None:
        """Where a queued session stands in line: 1 is the next to run (one whose worker is starting comes
        first), 2 the one after...; None if it is not queued."""
        with self._lock, self._store() as store:
            queued = [r.id for r in store.scan().rows if r.state == "queued"]
            launched = set(self._jobs)
        line = [i for i in queued if i in launched] + [i for i in queued if i not in launched]
        return line.index(sid) + 1 if sid in line else None

    def job(self, sid: int) -> Job | None:
        """The job running session `sid` for this service, if any (tests kill its process)."""
        with self._lock:
            return self._jobs.get(sid)

    # -- the thread --------------------------------------------------------------------------
    def _loop(self) -> None:
        store: SessionStore | None = None
        while not self._stopping.is_set():
            try:
                store = store or SessionStore(self.db_path)
                self._tick(store)
                self.error = None
            except Exception as exc:  # noqa: BLE001 - a locked database must not end the service: try again
                self.error = f"{type(exc).__name__}: {one_line(exc)}"
                log.warning("practice service: %s", self.error)
                if store is not None:
                    store.close()
                    store = None
            self._wake.wait(self.poll_seconds)
            self._wake.clear()
        if store is not None:
            store.close()

    def _tick(self, store: SessionStore) -> None:
        with self._lock:
            for sid, job in list(self._jobs.items()):
                if job.done():
                    del self._jobs[sid]
                    self._settle(store, sid, job)
            free = self.max_running - len(self._jobs)
            if free <= 0:
                return
            for row in store.list():  # by id: the oldest first
                if free <= 0 or self._stopping.is_set():
                    break
                if row.state == "queued" and row.id not in self._jobs:
                    self._jobs[row.id] = self._executor.start(self._work, (str(self.db_path), row.id))
                    free -= 1

    # -- settling what a worker could not say ----------------------------------------------------
    @staticmethod
    def _owns(row: SessionRow, job: Job) -> bool:
        """The session is run by this job's worker (a Ray worker's pid is unknown: taken as ours)."""
        pid = getattr(job, "pid", None)
        return pid is None or row.owner == owner_of(pid)

    def _settle(self, store: SessionStore, sid: int, job: Job) -> None:
        """A finished job: a session it left running (it died) or never started (it failed first) is failed."""
        try:
            row = store.get(sid)
        except SessionDatabaseError:  # deleted meanwhile
            return
        failure = job.failure()
        if row.state == "running" and self._owns(row, job):
            store.set_state(sid, "failed", failure or ENDED_REASON, if_owner=row.owner)
        elif row.state == "queued" and failure is not None:  # the worker failed before claiming it
            store.set_state(sid, "failed", failure)

    def _cancel(
        self, store: SessionStore, sid: int, job: Job, state: Literal["paused", "done"], reason: str | None
    ) -> bool:
        """Kill a job; if its worker had claimed the session meanwhile, set the session's state. True if so."""
        job.kill()
        self._jobs.pop(sid, None)
        row = store.get(sid)
        return (
            row.state == "running" and self._owns(row, job) and store.set_state(sid, state, reason, if_owner=row.owner)
        )

    @contextmanager
    def _store(self) -> Iterator[SessionStore]:
        store = SessionStore(self.db_path)
        try:
            yield store
        finally:
            store.close()
