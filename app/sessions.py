"""The server's practice sessions, shared by every tab (`tab.sessions`).

One `SessionHub` per server owns the `PracticeService` (which runs sessions in worker processes,
at most N at once, the rest queued) and polls the session database, so that every tab sees every
session, whoever started it (another tab, the command line, an earlier server). Tabs subscribe
and are told which session ids changed; they read the cached list (`rows`) and each session's
new games themselves. Sessions belong to the server: a tab that closes only unsubscribes.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from pathlib import Path

from labyrinth_core.errors import one_line
from labyrinth_core.sessions.service import PracticeService, gone_owner
from labyrinth_core.sessions.store import GameRow, SessionRow, SessionStore, UnreadableSession

log = logging.getLogger(__name__)
Listener = Callable[[set[int]], None]


def _fingerprint(row: SessionRow) -> tuple:
    """What a tab shows of a session (the heartbeat, which ticks on its own, is left out)."""
    return (row.state, row.reason, row.games_done, row.request, row.owner, row.teacher_mean)


class SessionHub:
    def __init__(
        self,
        db_path: Path,
        max_running: int | None = None,
        executor: str = "local",
        ray_address: str | None = None,
        poll_seconds: float = 0.5,
    ) -> None:
        self.db_path = Path(db_path)
        self.poll_seconds = poll_seconds
        self.service = PracticeService(
            self.db_path, max_running=max_running, executor=executor, ray_address=ray_address, poll_seconds=poll_seconds
        )
        self.error: str | None = None  # why the latest poll could not read the database, if it could not
        self._local = threading.local()
        self._lock = threading.Lock()
        self._poll_lock = threading.Lock()
        self._rows: list[SessionRow] = []
        self.unreadable: list[UnreadableSession] = []  # sessions whose stored values do not load, with why
        self._seen: dict[int, tuple] = {}
        self._listeners: dict[int, Listener] = {}
        self._next_key = 0
        self._stopped = threading.Event()
        self._thread: threading.Thread | None = None

    # --- reading ---------------------------------------------------------------------------
    def store(self) -> SessionStore:
        """A store for the calling thread (SQLite connections stay in the thread that opened them)."""
        store = getattr(self._local, "store", None)
        if store is None:
            store = self._local.store = SessionStore(self.db_path)
        return store

    def rows(self) -> list[SessionRow]:
        """Every session, by id, as of the latest poll."""
        with self._lock:
            return list(self._rows)

    def row(self, sid: int) -> SessionRow | None:
        with self._lock:
            return next((r for r in self._rows if r.id == sid), None)

    def games(self, sid: int, since: int = 0) -> list[GameRow]:
        return self.store().games(sid, since)

    # --- subscribers -----------------------------------------------------------------------
    def subscribe(self, callback: Listener) -> Callable[[], None]:
        """Call `callback(changed ids)` after each poll that saw a change; returns an unsubscribe."""
        with self._lock:
            key = self._next_key
            self._next_key += 1
            self._listeners[key] = callback

        def unsubscribe() -> None:
            with self._lock:
                self._listeners.pop(key, None)

        return unsubscribe

    def poll(self) -> set[int]:
        """Read the list once, keep it, tell the subscribers what changed; returns the changed ids."""
        with self._poll_lock:  # two polls at once must not keep the older list
            listing = self.store().scan()
            if any(r.state == "running" and gone_owner(r.owner) is not None for r in listing.rows):
                self.service.sessions()  # a runner died (a killed `practice start`): marked failed
                listing = self.store().scan()
            rows = listing.rows
            seen: dict[int, tuple] = {r.id: _fingerprint(r) for r in rows}
            seen |= {bad.id: ("unreadable", bad.reason) for bad in listing.unreadable}
            with self._lock:
                changed = {sid for sid, fp in seen.items() if self._seen.get(sid) != fp} | (
                    self._seen.keys() - seen.keys()
                )
                self._rows, self._seen, self.unreadable = rows, seen, listing.unreadable
                listeners = list(self._listeners.values()) if changed else []
        for bad in listing.unreadable:
            if bad.id in changed:
                log.warning("%s: %s", self.db_path, bad)
        for fn in listeners:
            try:
                fn(set(changed))
            except Exception:  # a tab going away must not keep the others from hearing
                log.exception("session listener failed")
        return changed

    # --- life ------------------------------------------------------------------------------
    def start(self) -> None:
        """Take the database (a second server on it refuses here), list it, then run and watch sessions.

        A database that is corrupt, locked or from a newer labyrinth raises here, at the start."""
        self.service.start()
        try:
            self.poll()
        except Exception:
            self.service.stop()
            raise
        self._thread = threading.Thread(target=self._poll_loop, name="session-poll", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Pause the running sessions (they resume with the next server) and stop watching."""
        if self._stopped.is_set():
            return
        self._stopped.set()
        if self._thread is not None:
            self._thread.join(self.poll_seconds + 5.0)
        self.service.stop()

    def _poll_loop(self) -> None:
        try:
            while not self._stopped.wait(self.poll_seconds):
                try:
                    self.poll()
                    self.error = None
                except Exception as exc:  # noqa: BLE001 - a locked or vanished file: say so, keep the list, try again
                    if self.error is None:
                        log.warning("reading the session database failed: %s", exc)
                    self.error = f"{type(exc).__name__}: {one_line(exc)}"
        finally:
            store = getattr(self._local, "store", None)
            if store is not None:
                store.close()
