"""The sessions database: every practice session's config, state, games and newest checkpoint, in SQLite.

One file (`runs/sessions.sqlite` by default) shared by the server, its workers and the CLI, each
process (and each thread: connections keep `check_same_thread`) with its own `SessionStore`.
WAL mode lets readers go on while one writer writes; every write is one short `BEGIN IMMEDIATE`
transaction, so a read-decide-write (a request, a claim) is atomic across processes. A busy
writer is waited for up to `busy_seconds`, then refused in words. Every failure to use the file
(a folder, not a database, corrupt, locked, made by a newer labyrinth) is a SessionDatabaseError
naming it: never an empty list that hides the sessions. Reads are bounded (BLOBs, JSON text),
and a session row that does not load is named, not skipped in silence (`scan`).
"""

from __future__ import annotations

import json
import logging
import math
import sqlite3
import time
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Self

import numpy as np
from pydantic import ValidationError

from ..errors import one_line
from ..files import describe_size, not_regular_reason
from ..npz_bytes import pack_arrays, unpack_arrays
from ..settings_history import SettingsBefore, fill_before
from ..strict_json import parse_json
from .config import SESSION_STATES, SessionConfig, SessionState, validation_message
from .errors import SessionDatabaseError
from .rows import Checkpoint, GameRow, Request, SessionListing, SessionRow, UnreadableSession
from .schema import SCHEMA_VERSION, check_schema, create_schema, read_schema

__all__ = [
    "SCHEMA_VERSION",
    "Checkpoint",
    "GameRow",
    "SessionDatabaseError",
    "SessionListing",
    "SessionRow",
    "SessionStore",
    "UnreadableSession",
    "default_sessions_db",
]

log = logging.getLogger(__name__)

BUSY_SECONDS = 5.0
MAX_BLOB_BYTES = 1 << 30  # a checkpoint or a trajectory larger than this is not one we wrote
MAX_TEXT_CHARS = 64 << 20  # a config, id list or checkpoint meta larger than this neither
_CLAIMABLE = ("queued", "paused", "failed")


def default_sessions_db() -> Path:
    """Where sessions live unless `--sessions-db` says otherwise (relative to the working folder)."""
    return Path("runs") / "sessions.sqlite"


# A stored config was stored whole, so one without a setting added since was created before it, with the
# behaviour it had then: the subgoal's velocity was the next primitive's first row's until commit 241e5be
# (SegmenterConfig.subgoal_velocity), and a Corner let the ball go when the board left the level band until
# corner_hold's default changed (a config from between the two holds corner_hold = "level" itself).
SESSION_SETTINGS_BEFORE: SettingsBefore = {
    ("observation", "segmenter", "subgoal_velocity"): "next_start",
    ("observation", "segmenter", "corner_hold"): "level",
}


class _Unreadable(Exception):
    """A stored value that does not load (raised inside the store, reported with the session's id)."""


class SessionStore:
    """The sessions database at `path`, created (with its folders) if missing, checked on every open."""

    def __init__(
        self,
        path: Path | str,
        busy_seconds: float = BUSY_SECONDS,
        max_blob_bytes: int = MAX_BLOB_BYTES,
        max_text_chars: int = MAX_TEXT_CHARS,
    ) -> None:
        self.path = Path(path)
        self.busy_seconds = busy_seconds
        self.max_blob_bytes = int(max_blob_bytes)
        self.max_text_chars = int(max_text_chars)  # written into SQL text: an int, nothing else
        self._configs: dict[int, tuple[str, SessionConfig]] = {}
        self._check_path()
        try:
            self._db = sqlite3.connect(self.path, timeout=busy_seconds, isolation_level=None)
        except sqlite3.Error as exc:
            raise self._error(exc) from None
        try:
            with self._guard():
                self._open()
        except BaseException:
            self._db.close()
            raise

    # -- opening ----------------------------------------------------------------------------
    def _check_path(self) -> None:
        try:
            if self.path.exists():
                kind = not_regular_reason(self.path.stat().st_mode)
                if kind is not None:
                    raise SessionDatabaseError(f"{self.path} is {kind}, not a sessions database file")
            else:
                self.path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise SessionDatabaseError(f"{self.path}: cannot use it ({one_line(exc)})") from None

    def _open(self) -> None:
        # Nothing is changed in a file until it is known to be ours (or empty): not even its journal mode.
        self._db.execute("BEGIN")  # the version and the tables from one snapshot
        try:
            version, tables = read_schema(self._db)
        finally:
            if self._db.in_transaction:
                self._db.execute("COMMIT")
        check_schema(self.path, version, tables)
        self._db.execute("PRAGMA foreign_keys = ON")
        self._use_wal()
        if version == 0:
            with self._write():
                version, tables = read_schema(self._db)  # another process may have created it meanwhile
                check_schema(self.path, version, tables)
                if version == 0:
                    create_schema(self._db)
        # An older schema (none yet: 1 is the first) would be migrated here, one version at a time,
        # each step in one BEGIN IMMEDIATE transaction (ALTER TABLE, or copy into new tables, then
        # PRAGMA user_version = step), so that a crash mid-way leaves a consistent older file.

    def _use_wal(self) -> None:
        """WAL mode (persistent in the file; readers never wait for the writer). Switching needs the
        file to itself, and SQLite refuses at once, without waiting, where waiting could deadlock (a
        new file opened by several processes together): so the switch is retried up to busy_seconds."""
        deadline = time.monotonic() + self.busy_seconds
        while True:
            try:
                if self._db.execute("PRAGMA journal_mode").fetchone()[0] != "wal":
                    self._db.execute("PRAGMA journal_mode = WAL")
                return
            except sqlite3.OperationalError as exc:
                if "locked" not in str(exc) or time.monotonic() >= deadline:
                    raise
                time.sleep(0.01)

    # -- errors and transactions ------------------------------------------------------------
    def _error(self, exc: sqlite3.Error) -> SessionDatabaseError:
        text = one_line(exc)
        name = getattr(exc, "sqlite_errorname", "")
        if name.startswith(("SQLITE_BUSY", "SQLITE_LOCKED")) or "locked" in text:
            return SessionDatabaseError(
                f"{self.path} is locked by another process (waited {self.busy_seconds:g} s): try again later"
            )
        if name.startswith(("SQLITE_NOTADB", "SQLITE_CORRUPT")) or "not a database" in text or "malformed" in text:
            return SessionDatabaseError(f"{self.path} is not a readable sessions database ({text})")
        return SessionDatabaseError(f"{self.path}: {text}")

    @contextmanager
    def _guard(self) -> Iterator[None]:
        """SQLite's errors about the file as SessionDatabaseError naming it (a closed store or a store used
        from another thread is the caller's bug, ProgrammingError, and left as it is)."""
        try:
            yield
        except (sqlite3.ProgrammingError, sqlite3.InterfaceError):
            raise
        except sqlite3.Error as exc:
            raise self._error(exc) from None

    @contextmanager
    def _write(self) -> Iterator[sqlite3.Connection]:
        """One write transaction, taken at once (IMMEDIATE) so that what it reads stays true until it commits."""
        self._db.execute("BEGIN IMMEDIATE")
        try:
            yield self._db
        except BaseException:
            if self._db.in_transaction:
                self._db.execute("ROLLBACK")
            raise
        self._db.execute("COMMIT")

    @contextmanager
    def _read(self) -> Iterator[sqlite3.Connection]:
        """One read transaction: the statements in it see one snapshot of the file."""
        with self._guard():
            self._db.execute("BEGIN")
            try:
                yield self._db
            finally:
                if self._db.in_transaction:
                    self._db.execute("COMMIT")

    def _missing(self, sid: int) -> SessionDatabaseError:
        return SessionDatabaseError(f"no session {sid} in {self.path}")

    def _unreadable(self, sid: int, reason: str) -> SessionDatabaseError:
        return SessionDatabaseError(f"session {sid} in {self.path} is unreadable: {reason}")

    def _exists(self, db: sqlite3.Connection, sid: int) -> bool:
        return db.execute("SELECT 1 FROM sessions WHERE id = ?", (sid,)).fetchone() is not None

    # -- sessions -----------------------------------------------------------------------------
    def create(self, config: SessionConfig, demo_ids: list[str], teacher_mean: float | None) -> int:
        """A new session, queued; its id. `demo_ids` are the demonstrations picked for it."""
        if not demo_ids or not all(isinstance(d, str) and d for d in demo_ids):
            raise SessionDatabaseError("a session needs demonstrations: demo_ids must be non-empty strings")
        if teacher_mean is not None and not math.isfinite(teacher_mean):
            raise SessionDatabaseError(f"the teacher's mean time must be a finite number (got {teacher_mean})")
        created = datetime.now(timezone.utc).isoformat(timespec="seconds")
        with self._guard(), self._write() as db:
            cur = db.execute(
                "INSERT INTO sessions (created, config, state, demo_ids, teacher_mean) VALUES (?, ?, 'queued', ?, ?)",
                (
                    created,
                    config.model_dump_json(),
                    json.dumps(list(demo_ids)),
                    None if teacher_mean is None else float(teacher_mean),
                ),
            )
            return int(cur.lastrowid)

    def _select_sessions(self, db: sqlite3.Connection, where: str = "", args: tuple = ()) -> list[tuple]:
        # Oversized text is not fetched: length() is read first and the text only when within bounds.
        limit = self.max_text_chars
        return db.execute(
            f"SELECT id, created, CASE WHEN length(config) <= {limit} THEN config END, length(config), state, reason, "
            f"CASE WHEN length(demo_ids) <= {limit} THEN demo_ids END, length(demo_ids), teacher_mean, games_done, "
            f"request, owner, heartbeat FROM sessions {where} ORDER BY id",
            args,
        ).fetchall()

    def _session(self, r: tuple) -> SessionRow:
        sid, created, config, config_len, state, reason, ids, ids_len, teacher, done, request, owner, beat = r
        if config is None:
            raise _Unreadable(f"its config is {config_len} characters, over the limit of {self.max_text_chars}")
        if ids is None:
            raise _Unreadable(f"its demo_ids are {ids_len} characters, over the limit of {self.max_text_chars}")
        cfg = self._config(sid, config)
        try:
            demo_ids = parse_json(ids)
        except ValueError as exc:
            raise _Unreadable(f"its demo_ids are not JSON ({exc})") from None
        try:
            return SessionRow(
                id=sid,
                created=created,
                config=cfg,
                state=state,
                reason=reason,
                demo_ids=demo_ids,
                teacher_mean=teacher,
                games_done=done,
                request=request,
                owner=owner,
                heartbeat=beat,
            )
        except ValidationError as err:
            raise _Unreadable(validation_message(err)) from None

    def _config(self, sid: int, text: str) -> SessionConfig:
        """The config stored as `text`, parsed once per store: a config never changes after `create`, and
        the app lists every session twice a second (the text is compared, so a changed row is parsed again)."""
        cached = self._configs.get(sid)
        if cached is not None and cached[0] == text:
            return cached[1]
        try:
            cfg = SessionConfig.model_validate(fill_before(parse_json(text), SESSION_SETTINGS_BEFORE))
        except ValidationError as err:
            raise _Unreadable(f"its config does not load ({validation_message(err)})") from None
        except ValueError as err:  # not JSON at all
            raise _Unreadable(f"its config does not load ({err})") from None
        self._configs[sid] = (text, cfg)
        return cfg

    def get(self, sid: int) -> SessionRow:
        """The session `sid`; SessionDatabaseError if there is none or it does not load."""
        with self._read() as db:
            rows = self._select_sessions(db, "WHERE id = ?", (sid,))
        if not rows:
            raise self._missing(sid)
        try:
            return self._session(rows[0])
        except _Unreadable as exc:
            raise self._unreadable(sid, str(exc)) from None

    def scan(self) -> SessionListing:
        """Every session by id: those that load, and those that do not with the reason (for the app and CLI to say)."""
        with self._read() as db:
            rows = self._select_sessions(db)
        good, bad = [], []
        for r in rows:
            try:
                good.append(self._session(r))
            except _Unreadable as exc:
                bad.append(UnreadableSession(int(r[0]), str(exc)))
        return SessionListing(good, bad)

    def list(self) -> list[SessionRow]:
        """Every session that loads, by id; each one that does not is logged by name (`scan` returns them)."""
        listing = self.scan()
        for bad in listing.unreadable:
            log.warning("%s: %s", self.path, bad)
        return listing.rows

    # -- games --------------------------------------------------------------------------------
    def games(self, sid: int, since: int = 0) -> list[GameRow]:
        """The session's games numbered `since` or more, in order."""
        with self._read() as db:
            if not self._exists(db, sid):
                raise self._missing(sid)
            rows = db.execute(
                "SELECT game, time, completed, hole_falls, resets, primitives, wall_s FROM games "
                "WHERE session = ? AND game >= ? ORDER BY game",
                (sid, since),
            ).fetchall()
        out = []
        for game, t, completed, falls, resets, prims, wall in rows:
            try:
                out.append(
                    GameRow(
                        game=game,
                        time=t,
                        completed=completed,
                        hole_falls=falls,
                        resets=resets,
                        primitives=prims,
                        wall_s=wall,
                    )
                )
            except ValidationError as err:
                raise self._unreadable(sid, f"game {game}: {validation_message(err)}") from None
        return out

    def record_game(self, sid: int, row: GameRow, trajectory: Mapping[str, np.ndarray] | None = None) -> None:
        """Keep a finished game (a replayed one overwrites its row), count the games, beat the heart;
        with a trajectory, it becomes the session's last game."""
        blob = self._pack(trajectory, "the trajectory") if trajectory is not None else None
        with self._guard(), self._write() as db:
            if not self._exists(db, sid):
                raise self._missing(sid)
            db.execute(
                "INSERT INTO games (session, game, time, completed, hole_falls, resets, primitives, wall_s) "
                "VALUES (?, ?, ?, ?, ?, ?, ?, ?) ON CONFLICT (session, game) DO UPDATE SET time = excluded.time, "
                "completed = excluded.completed, hole_falls = excluded.hole_falls, resets = excluded.resets, "
                "primitives = excluded.primitives, wall_s = excluded.wall_s",
                (sid, row.game, row.time, int(row.completed), row.hole_falls, row.resets, row.primitives, row.wall_s),
            )
            db.execute(
                "UPDATE sessions SET games_done = (SELECT COUNT(*) FROM games WHERE session = ?), "
                "heartbeat = ? WHERE id = ?",
                (sid, time.time(), sid),
            )
            if blob is not None:
                db.execute(
                    "INSERT INTO last_games (session, game, arrays) VALUES (?, ?, ?) ON CONFLICT (session) "
                    "DO UPDATE SET game = excluded.game, arrays = excluded.arrays",
                    (sid, row.game, blob),
                )

    def last_game(self, sid: int) -> tuple[int, dict[str, np.ndarray]] | None:
        """The newest recorded trajectory (its game index and arrays), None if no game left one."""
        with self._read() as db:
            if not self._exists(db, sid):
                raise self._missing(sid)
            found = db.execute("SELECT game, length(arrays) FROM last_games WHERE session = ?", (sid,)).fetchone()
            if found is None:
                return None
            game, size = found
            self._check_blob(sid, size, f"game {game}'s trajectory")
            blob = db.execute("SELECT arrays FROM last_games WHERE session = ?", (sid,)).fetchone()[0]
        return int(game), self._unpack(sid, blob, f"game {game}'s trajectory")

    # -- checkpoints --------------------------------------------------------------------------
    def save_checkpoint(self, sid: int, games: int, arrays: Mapping[str, np.ndarray], meta: dict) -> None:
        """The learner's state after `games` games; it replaces the one before (only the newest is kept)."""
        if not isinstance(games, int) or games < 0:
            raise SessionDatabaseError(f"a checkpoint's games must be a count, 0 or more (got {games!r})")
        blob = self._pack(arrays, "the checkpoint")
        try:
            meta_text = json.dumps(meta, allow_nan=False)
        except (TypeError, ValueError) as exc:
            raise SessionDatabaseError(f"a checkpoint's meta must be plain JSON data ({one_line(exc)})") from None
        if not isinstance(meta, dict):
            raise SessionDatabaseError(f"a checkpoint's meta must be a dict (got {type(meta).__name__})")
        with self._guard(), self._write() as db:
            if not self._exists(db, sid):
                raise self._missing(sid)
            db.execute(
                "INSERT INTO checkpoints (session, games, arrays, meta) VALUES (?, ?, ?, ?) ON CONFLICT "
                "(session) DO UPDATE SET games = excluded.games, arrays = excluded.arrays, meta = excluded.meta",
                (sid, games, blob, meta_text),
            )

    def checkpoint(self, sid: int) -> Checkpoint | None:
        """The newest checkpoint, None before the first."""
        with self._read() as db:
            if not self._exists(db, sid):
                raise self._missing(sid)
            found = db.execute(
                "SELECT games, length(arrays), length(meta) FROM checkpoints WHERE session = ?", (sid,)
            ).fetchone()
            if found is None:
                return None
            games, size, meta_len = found
            self._check_blob(sid, size, "its checkpoint")
            if meta_len > self.max_text_chars:
                raise self._unreadable(
                    sid, f"its checkpoint's meta is {meta_len} characters, over the limit of {self.max_text_chars}"
                )
            blob, meta_text = db.execute("SELECT arrays, meta FROM checkpoints WHERE session = ?", (sid,)).fetchone()
        arrays = self._unpack(sid, blob, "its checkpoint")
        try:
            meta = parse_json(meta_text)
        except ValueError as exc:
            raise self._unreadable(sid, f"its checkpoint's meta is not JSON ({exc})") from None
        if not isinstance(meta, dict):
            raise self._unreadable(sid, "its checkpoint's meta is not a JSON object")
        return Checkpoint(int(games), arrays, meta)

    def _pack(self, arrays: Mapping[str, np.ndarray], what: str) -> bytes:
        try:
            blob = pack_arrays(arrays)
        except ValueError as exc:
            raise SessionDatabaseError(f"{what} cannot be stored: {exc}") from None
        if len(blob) > self.max_blob_bytes:
            raise SessionDatabaseError(
                f"{what} is {len(blob)} bytes, over the {describe_size(self.max_blob_bytes)} limit"
            )
        return blob

    def _check_blob(self, sid: int, size: int | None, what: str) -> None:
        if size is None:
            raise self._unreadable(sid, f"{what} is missing (NULL)")
        if size > self.max_blob_bytes:
            raise self._unreadable(sid, f"{what} is {size} bytes, over the {describe_size(self.max_blob_bytes)} limit")

    def _unpack(self, sid: int, blob: Any, what: str) -> dict[str, np.ndarray]:
        if not isinstance(blob, bytes):
            raise self._unreadable(sid, f"{what} is not binary data")
        try:
            return unpack_arrays(blob, self.max_blob_bytes)
        except ValueError as exc:
            raise self._unreadable(sid, f"{what} does not load: {one_line(exc)}") from None

    # -- states and requests ------------------------------------------------------------------
    def claim(self, sid: int, owner: str) -> bool:
        """Make a queued, paused or failed session ours (running); False if another process has it or it is done.

        One UPDATE with the state in its WHERE: of several processes claiming at once, exactly one wins."""
        with self._guard(), self._write() as db:
            cur = db.execute(
                "UPDATE sessions SET state = 'running', owner = ?, heartbeat = ?, request = NULL, reason = NULL "
                f"WHERE id = ? AND state IN {_CLAIMABLE}",
                (owner, time.time(), sid),
            )
            if cur.rowcount == 1:
                return True
            if not self._exists(db, sid):
                raise self._missing(sid)
            return False

    def set_state(
        self, sid: int, state: SessionState, reason: str | None = None, *, if_owner: str | None = None
    ) -> bool:
        """Set the state (and its reason, None clears it); leaving `running` clears the owner and any request.

        With `if_owner`, only while the session is running under that owner (True if it was): a runner
        ending its own session, or a process marking a dead owner's session failed, never overwrites
        the state of a session another process has claimed since it looked."""
        if state not in SESSION_STATES:
            raise ValueError(f"unknown session state {state!r}")
        guard = "" if if_owner is None else " AND state = 'running' AND owner = ?4"
        args = (state, reason, sid) if if_owner is None else (state, reason, sid, if_owner)
        with self._guard(), self._write() as db:
            cur = db.execute(
                "UPDATE sessions SET state = ?1, reason = ?2, owner = CASE WHEN ?1 = 'running' THEN owner END, "
                f"request = CASE WHEN ?1 = 'running' THEN request END WHERE id = ?3{guard}",
                args,
            )
            if cur.rowcount == 1:
                return True
            if not self._exists(db, sid):
                raise self._missing(sid)
            return False

    def request(self, sid: int, what: Request) -> SessionRow:
        """Ask a session to pause or stop. A running one is asked (its runner obeys after the current game;
        a stop is never weakened into a pause); one not running changes at once: stop -> done ("stopped"),
        queued + pause -> paused (paused or failed + pause: unchanged). A done session refuses."""
        if what not in ("pause", "stop"):
            raise ValueError(f"a request is pause or stop (got {what!r})")
        with self._guard(), self._write() as db:
            found = db.execute("SELECT state, request FROM sessions WHERE id = ?", (sid,)).fetchone()
            if found is None:
                raise self._missing(sid)
            state, asked = found
            if state == "done":
                raise SessionDatabaseError(f"session {sid} is done")
            if state == "running":
                db.execute(
                    "UPDATE sessions SET request = ? WHERE id = ?",
                    ("stop" if "stop" in (what, asked) else "pause", sid),
                )
            elif what == "stop":
                db.execute(
                    "UPDATE sessions SET state = 'done', reason = 'stopped', request = NULL, owner = NULL WHERE id = ?",
                    (sid,),
                )
            elif state == "queued":
                db.execute("UPDATE sessions SET state = 'paused', reason = NULL WHERE id = ?", (sid,))
        return self.get(sid)

    def requested(self, sid: int) -> Request | None:
        """What the session's runner is asked to do after its current game (None: go on)."""
        with self._guard():
            found = self._db.execute("SELECT request FROM sessions WHERE id = ?", (sid,)).fetchone()
        if found is None:
            raise self._missing(sid)
        return found[0]

    def requeue(self, sid: int) -> SessionRow:
        """Put a paused or failed session back in the queue (a queued one stays); running or done refuse."""
        with self._guard(), self._write() as db:
            found = db.execute("SELECT state FROM sessions WHERE id = ?", (sid,)).fetchone()
            if found is None:
                raise self._missing(sid)
            if found[0] in ("running", "done"):
                raise SessionDatabaseError(f"session {sid} is {found[0]}")
            db.execute(
                "UPDATE sessions SET state = 'queued', reason = NULL, request = NULL, owner = NULL WHERE id = ?", (sid,)
            )
        return self.get(sid)

    # -- lifetime ---------------------------------------------------------------------------
    def close(self) -> None:
        self._db.close()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
