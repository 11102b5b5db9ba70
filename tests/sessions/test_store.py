"""The sessions database: what is saved loads back exactly; a bad file or row is named, never an empty list."""

from __future__ import annotations

import io
import json
import logging
import os
import sqlite3
import subprocess
import sys
import threading
import time
import zipfile
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import pytest

from labyrinth_core.sessions.config import SessionConfig
from labyrinth_core.sessions.store import (
    SCHEMA_VERSION,
    GameRow,
    SessionDatabaseError,
    SessionStore,
    UnreadableSession,
    default_sessions_db,
)

CONFIG = SessionConfig(maze="brio-easy", games=4, demos=2, seed=7, checkpoint_every=2)
IDS = ["teacher-0003", "teacher-0011"]
ROOT = Path(__file__).resolve().parents[2]


def game(i: int, t: float = 30.0, **kw) -> GameRow:
    return GameRow(
        **{"game": i, "time": t, "completed": True, "hole_falls": 1, "resets": 0, "primitives": 9, "wall_s": 0.5, **kw}
    )


@pytest.fixture
def db(tmp_path):
    return tmp_path / "runs" / "sessions.sqlite"


@pytest.fixture
def store(db):
    with SessionStore(db) as s:
        yield s


def test_default_file():
    assert default_sessions_db().as_posix() == "runs/sessions.sqlite"


def test_a_new_file_is_wal_with_the_schema_version_and_its_folders(db):
    SessionStore(db).close()
    raw = sqlite3.connect(db)
    assert raw.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    assert raw.execute("PRAGMA user_version").fetchone()[0] == SCHEMA_VERSION


def test_each_connection_enforces_foreign_keys_and_waits_five_seconds_for_a_writer(store):
    assert store._db.execute("PRAGMA foreign_keys").fetchone()[0] == 1
    assert store._db.execute("PRAGMA busy_timeout").fetchone()[0] == 5000
    with pytest.raises(sqlite3.IntegrityError):  # a game of no session cannot exist, even written by hand
        store._db.execute("INSERT INTO games VALUES (99, 0, 1.0, 1, 0, 0, NULL, 0.1)")


def test_create_then_get_loads_back_exactly(store):
    sid = store.create(CONFIG, IDS, 21.25)
    row = store.get(sid)
    assert (row.id, row.config, row.state, row.demo_ids, row.teacher_mean) == (sid, CONFIG, "queued", IDS, 21.25)
    assert (row.reason, row.games_done, row.request, row.owner, row.heartbeat) == (None, 0, None, None, None)
    created = datetime.fromisoformat(row.created)
    assert created.tzinfo == timezone.utc and abs((datetime.now(timezone.utc) - created).total_seconds()) < 60


def test_sessions_survive_a_reopen_and_list_by_id(db):
    with SessionStore(db) as s:
        a = s.create(CONFIG, IDS, None)
        b = s.create(SessionConfig(learner="direct", demo_ids=["x"]), ["x"], 3.0)
    with SessionStore(db) as s:
        rows = s.list()
    assert [r.id for r in rows] == [a, b] and a < b
    assert rows[1].config.learner == "direct" and rows[0].teacher_mean is None


def test_unknown_session_is_named(store, db):
    for call in (
        lambda: store.get(7),
        lambda: store.games(7),
        lambda: store.checkpoint(7),
        lambda: store.last_game(7),
        lambda: store.requested(7),
        lambda: store.record_game(7, game(0)),
        lambda: store.save_checkpoint(7, 0, {}, {}),
        lambda: store.claim(7, "h:1"),
        lambda: store.set_state(7, "paused"),
        lambda: store.request(7, "stop"),
        lambda: store.requeue(7),
    ):
        with pytest.raises(SessionDatabaseError, match=f"^no session 7 in {db}$"):
            call()


def test_create_refuses_no_demonstrations_and_a_nan_teacher(store):
    with pytest.raises(SessionDatabaseError, match="demonstrations"):
        store.create(CONFIG, [], None)
    with pytest.raises(SessionDatabaseError, match="finite"):
        store.create(CONFIG, IDS, float("nan"))
    assert store.list() == []


# -- games, trajectories, checkpoints ---------------------------------------------------------
def test_games_in_order_since_and_a_replayed_game_overwrites(store):
    sid = store.create(CONFIG, IDS, None)
    for i in (2, 0, 1):
        store.record_game(sid, game(i, t=10.0 + i))
    store.record_game(sid, game(1, t=99.5, completed=False, primitives=None))  # replayed after a resume
    rows = store.games(sid)
    assert [g.game for g in rows] == [0, 1, 2]
    assert rows[1] == game(1, t=99.5, completed=False, primitives=None)
    assert store.games(sid, since=2) == [game(2, t=12.0)]
    assert store.get(sid).games_done == 3


def test_record_game_beats_the_heart(store):
    sid = store.create(CONFIG, IDS, None)
    before = time.time()
    store.record_game(sid, game(0))
    assert before <= store.get(sid).heartbeat <= time.time()


def test_last_game_is_the_newest_trajectory(store):
    sid = store.create(CONFIG, IDS, None)
    assert store.last_game(sid) is None
    first = {k: np.linspace(0, 1, 5, dtype=np.float32) for k in ("t", "x", "y", "tilt_x", "tilt_y")}
    store.record_game(sid, game(0), first)
    store.record_game(sid, game(1))  # no trajectory: the last one stays
    index, arrays = store.last_game(sid)
    assert index == 0 and arrays.keys() == first.keys()
    assert all(arrays[k].dtype == np.float32 and np.array_equal(arrays[k], first[k]) for k in first)
    second = {"t": np.arange(3, dtype=np.float32)}
    store.record_game(sid, game(2), second)
    index, arrays = store.last_game(sid)
    assert index == 2 and list(arrays) == ["t"] and np.array_equal(arrays["t"], second["t"])


ARRAYS = {
    "f16": np.array([1.5, -2], np.float16),
    "f32": np.random.default_rng(0).random((3, 4), np.float32),
    "f64be": np.arange(6, dtype=">f8").reshape(2, 3),
    "i8": np.array([-128, 127], np.int8),
    "u64": np.array([2**64 - 1], np.uint64),
    "bool": np.array([[True], [False]]),
    "c128": np.array([1 + 2j]),
    "scalar": np.array(3.25),
    "empty": np.zeros((0, 6), np.int32),
    "fortran": np.asfortranarray(np.eye(3)),
    "text": np.array(["ab", "çd"]),
    "when": np.array(["2025-01-01"], "datetime64[D]"),
    "record": np.array([(1, 2.5)], dtype=[("n", "<i4"), ("v", "<f8")]),
    "file": np.ones(2),
    "allow_pickle": np.zeros(1),  # np.savez's own parameter names
}


def test_checkpoint_arrays_and_meta_load_back_exactly(store):
    sid = store.create(CONFIG, IDS, None)
    assert store.checkpoint(sid) is None
    meta = {"learner": "tables", "games": [1, 2], "nested": {"x": None, "y": 0.1}, "ü": "ok"}
    store.save_checkpoint(sid, 4, ARRAYS, meta)
    cp = store.checkpoint(sid)
    assert cp.games == 4 and cp.meta == meta and cp.arrays.keys() == ARRAYS.keys()
    for name, want in ARRAYS.items():
        got = cp.arrays[name]
        assert got.dtype == want.dtype and got.shape == want.shape, name
        assert np.array_equal(got, want), name


def test_only_the_newest_checkpoint_is_kept(store, db):
    sid = store.create(CONFIG, IDS, None)
    store.save_checkpoint(sid, 2, {"q": np.zeros(3)}, {"n": 2})
    store.save_checkpoint(sid, 4, {"w": np.ones(2)}, {"n": 4})
    cp = store.checkpoint(sid)
    assert (cp.games, list(cp.arrays), cp.meta) == (4, ["w"], {"n": 4})
    assert sqlite3.connect(db).execute("SELECT COUNT(*) FROM checkpoints").fetchone()[0] == 1


@pytest.mark.parametrize(
    "arrays,meta,match",
    [
        ({"o": np.array([{}], dtype=object)}, {}, "Python objects"),
        ({"": np.zeros(1)}, {}, "non-empty strings"),
        ({"a": np.zeros(1)}, {"x": float("nan")}, "plain JSON"),
        ({"a": np.zeros(1)}, {"x": object()}, "plain JSON"),
        ({"a": np.zeros(1)}, [1], "must be a dict"),
    ],
)
def test_a_checkpoint_that_cannot_be_stored_is_refused_and_the_old_one_kept(store, arrays, meta, match):
    sid = store.create(CONFIG, IDS, None)
    store.save_checkpoint(sid, 1, {"a": np.zeros(1)}, {"ok": True})
    with pytest.raises(SessionDatabaseError, match=match):
        store.save_checkpoint(sid, 2, arrays, meta)
    assert store.checkpoint(sid).meta == {"ok": True}


# -- bounded reads and unreadable rows --------------------------------------------------------
def test_a_blob_over_the_limit_is_refused_on_write_and_on_read(db):
    with SessionStore(db, max_blob_bytes=1 << 20) as small:
        sid = small.create(CONFIG, IDS, None)
        with pytest.raises(SessionDatabaseError, match="over the 1 MiB limit"):
            small.save_checkpoint(sid, 1, {"big": np.zeros(300_000)}, {})
        with pytest.raises(SessionDatabaseError, match="over the 1 MiB limit"):
            small.record_game(sid, game(0), {"t": np.zeros(300_000)})
        assert small.games(sid) == []  # nothing half-written
    with SessionStore(db) as large:
        large.save_checkpoint(sid, 1, {"big": np.zeros(300_000)}, {})
        large.record_game(sid, game(0), {"t": np.zeros(300_000)})
    with SessionStore(db, max_blob_bytes=1 << 20) as small:
        with pytest.raises(SessionDatabaseError, match=f"session {sid} in .* is unreadable: its checkpoint is"):
            small.checkpoint(sid)
        with pytest.raises(SessionDatabaseError, match="unreadable: game 0's trajectory is"):
            small.last_game(sid)


def test_a_deflated_blob_that_expands_past_the_limit_is_refused(db):
    with SessionStore(db, max_blob_bytes=1 << 20) as store:
        sid = store.create(CONFIG, IDS, None)
        store.save_checkpoint(sid, 1, {"a": np.zeros(1)}, {})
        bomb = io.BytesIO()
        np.savez_compressed(bomb, a=np.zeros(1 << 20))  # 8 MiB of zeros in a few KiB
        assert len(bomb.getvalue()) < 1 << 20
        with sqlite3.connect(db) as raw:
            raw.execute("UPDATE checkpoints SET arrays = ?", (bomb.getvalue(),))
        with pytest.raises(SessionDatabaseError, match="hold 8388736 bytes, over the 1 MiB limit"):
            store.checkpoint(sid)


def test_a_deflated_blob_within_the_limit_that_inflates_is_refused(db):
    with SessionStore(db) as store:  # the 1 GiB limit: 8 MiB is under it, but no stored checkpoint inflates
        sid = store.create(CONFIG, IDS, None)
        store.save_checkpoint(sid, 1, {"a": np.zeros(1)}, {})
        bomb = io.BytesIO()
        np.savez_compressed(bomb, a=np.zeros(1 << 20))
        with sqlite3.connect(db) as raw:
            raw.execute("UPDATE checkpoints SET arrays = ?", (bomb.getvalue(),))
        with pytest.raises(SessionDatabaseError, match=r"would inflate [\d,]+ bytes to 8,388,736: not stored as"):
            store.checkpoint(sid)


def _npz_with_header(header: bytes) -> bytes:
    """A stored npz whose one member is an npy header and no data."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_STORED) as zf:
        zf.writestr("q.npy", header)
    return buf.getvalue()


def _npy_header(text: str) -> bytes:
    body = text.encode("latin1")
    body += b" " * (-(10 + len(body) + 1) % 64) + b"\n"
    return b"\x93NUMPY\x01\x00" + len(body).to_bytes(2, "little") + body


@pytest.mark.parametrize(
    "header,match",
    [
        (
            _npy_header("{'descr': '<f8', 'fortran_order': False, 'shape': (3000000, 3000000), }"),
            r"q\.npy: its header claims shape \(3000000, 3000000\) of float64 \(72,000,000,000,000 bytes\), but it holds 0",
        ),
        (_npy_header("{'descr': '|O', 'fortran_order': False, 'shape': (1,), }"), "holds Python objects"),
        (b"\x93NUMPY\x09\x00", "q.npy: not an npy header"),
        (b"PK not numpy at all", "q.npy: not an npy header"),
    ],
    ids=["a 64 TiB shape", "objects", "an unknown version", "no magic"],
)
def test_a_checkpoint_whose_npy_header_lies_is_named_not_allocated(store, db, header, match):
    sid = store.create(CONFIG, IDS, None)
    store.save_checkpoint(sid, 1, {"a": np.zeros(1)}, {})
    with sqlite3.connect(db) as raw:
        raw.execute("UPDATE checkpoints SET arrays = ?", (_npz_with_header(header),))
    with pytest.raises(
        SessionDatabaseError, match=f"^session {sid} in {db} is unreadable: its checkpoint does not load: "
    ):
        store.checkpoint(sid)
    with pytest.raises(SessionDatabaseError, match=match):
        store.checkpoint(sid)


@pytest.mark.parametrize(
    "blob,match",
    [
        (b"not a zip", "its checkpoint does not load: not npz data"),
        ("some text", "its checkpoint is not binary data"),
    ],
)
def test_a_damaged_checkpoint_is_named(store, db, blob, match):
    sid = store.create(CONFIG, IDS, None)
    store.save_checkpoint(sid, 1, {"a": np.zeros(1)}, {})
    with sqlite3.connect(db) as raw:
        raw.execute("UPDATE checkpoints SET arrays = ?", (blob,))
    with pytest.raises(SessionDatabaseError, match=f"^session {sid} in {db} is unreadable: {match}"):
        store.checkpoint(sid)


def test_a_bad_row_is_named_and_the_rest_listed(store, db, caplog):
    a, b, c = (store.create(CONFIG, IDS, None) for _ in range(3))
    with sqlite3.connect(db) as raw:
        raw.execute("UPDATE sessions SET config = ? WHERE id = ?", ('{"learner": "sarsa"}', b))
        raw.execute("UPDATE sessions SET demo_ids = '[1, ' WHERE id = ?", (c,))
    with pytest.raises(
        SessionDatabaseError,
        match=f"^session {b} in {db} is unreadable: its config does not load "
        r"\(learner: Input should be",
    ):
        store.get(b)
    listing = store.scan()
    assert [r.id for r in listing.rows] == [a]
    assert [u.id for u in listing.unreadable] == [b, c]
    assert str(listing.unreadable[1]).startswith(f"session {c} is unreadable: its demo_ids are not JSON")
    with caplog.at_level(logging.WARNING):
        assert [r.id for r in store.list()] == [a]
    assert f"session {b} is unreadable" in caplog.text and f"session {c} is unreadable" in caplog.text


def test_a_config_changed_in_the_file_is_read_again(store, db):
    sid = store.create(CONFIG, IDS, None)
    assert store.scan().rows[0].config == CONFIG  # parsed once, then kept
    other = SessionConfig(learner="direct", demo_ids=["z"])
    with sqlite3.connect(db) as raw:
        raw.execute("UPDATE sessions SET config = ?", (other.model_dump_json(),))
    assert store.get(sid).config == other
    with sqlite3.connect(db) as raw:
        raw.execute("UPDATE sessions SET config = '{}x'")
    assert [u.id for u in store.scan().unreadable] == [sid]


def test_a_config_stored_before_a_segmenter_setting_resumes_with_the_old_segmentation(store, db):
    # Configs are stored whole, so one without `subgoal_velocity` was created before commit 241e5be, when a
    # subgoal's velocity was the next primitive's first row's: a session resumed after upgrading keeps it.
    sid = store.create(CONFIG, IDS, None)
    assert store.get(sid).config.observation.segmenter.subgoal_velocity == "arrival"  # the default now
    data = json.loads(CONFIG.model_dump_json())
    del data["observation"]["segmenter"]["subgoal_velocity"]
    with sqlite3.connect(db) as raw:
        raw.execute("UPDATE sessions SET config = ?", (json.dumps(data),))
    old = store.get(sid).config
    assert old.observation.segmenter.subgoal_velocity == "next_start"
    assert old.observation.segmenter.corner_hold == "into_walls"  # stored with the config: kept as it was
    assert old.model_copy(update={"observation": CONFIG.observation}) == CONFIG  # nothing else moved
    # older still, from before corner_hold existed: the Corner let go when the board left the level band
    del data["observation"]["segmenter"]["corner_hold"]
    with sqlite3.connect(db) as raw:
        raw.execute("UPDATE sessions SET config = ?", (json.dumps(data),))
    assert store.get(sid).config.observation.segmenter.corner_hold == "level"
    for damaged in ({"observation": "x"}, {"observation": {"segmenter": 3}}, [1]):  # named, not a crash
        with sqlite3.connect(db) as raw:
            raw.execute("UPDATE sessions SET config = ?", (json.dumps(damaged),))
        assert [u.id for u in store.scan().unreadable] == [sid]


def test_an_oversized_config_is_not_read(db):
    with SessionStore(db) as store:
        sid = store.create(CONFIG, IDS, None)
    with SessionStore(db, max_text_chars=100) as tight:
        assert tight.scan().unreadable == [
            UnreadableSession(sid, f"its config is {len(CONFIG.model_dump_json())} characters, over the limit of 100")
        ]


def test_a_bad_game_row_is_named(store, db):
    sid = store.create(CONFIG, IDS, None)
    store.record_game(sid, game(0))
    with sqlite3.connect(db) as raw:
        raw.execute("UPDATE games SET hole_falls = -3")
    with pytest.raises(SessionDatabaseError, match=f"session {sid} .*unreadable: game 0: hole_falls"):
        store.games(sid)


# -- files that are not a sessions database ---------------------------------------------------
def test_a_newer_schema_is_refused_naming_both_versions(db):
    SessionStore(db).close()
    with sqlite3.connect(db) as raw:
        raw.execute("PRAGMA user_version = 3")
    with pytest.raises(SessionDatabaseError, match=f"^{db} was made by a newer labyrinth \\(schema 3 > 1\\)"):
        SessionStore(db)


@pytest.mark.parametrize("content", [b"\x00garbage" * 700, b"SQLite format 3\x00" + b"\xff" * 4000])
def test_garbage_bytes_are_not_a_database(db, content):
    db.parent.mkdir(parents=True)
    db.write_bytes(content)
    with pytest.raises(SessionDatabaseError, match=f"^{db} is not a readable sessions database"):
        SessionStore(db).list()
    assert db.read_bytes() == content  # nothing lost


def test_a_corrupt_page_is_an_error_not_an_empty_list(db):
    with SessionStore(db) as store:
        for _ in range(40):
            store.create(CONFIG, IDS, None)
    with sqlite3.connect(db) as raw:
        raw.execute("PRAGMA wal_checkpoint(TRUNCATE)")
        page = raw.execute("PRAGMA page_size").fetchone()[0]
        pages = raw.execute("PRAGMA page_count").fetchone()[0]
    data = bytearray(db.read_bytes())
    for p in range(1, pages):  # every page but the first (the header and schema)
        data[p * page : (p + 1) * page] = b"\xa5" * page
    db.write_bytes(bytes(data))
    with pytest.raises(SessionDatabaseError, match=f"^{db}"):
        SessionStore(db).list()


def test_a_folder_is_not_a_database(tmp_path):
    with pytest.raises(SessionDatabaseError, match=f"^{tmp_path} is a folder, not a sessions database file$"):
        SessionStore(tmp_path)


def test_a_parent_that_is_a_file_is_named(tmp_path):
    (tmp_path / "runs").write_text("x")
    with pytest.raises(SessionDatabaseError, match="runs/sessions.sqlite: cannot use it"):
        SessionStore(tmp_path / "runs" / "sessions.sqlite")


def test_another_programs_database_is_refused_untouched(db):
    db.parent.mkdir(parents=True)
    with sqlite3.connect(db) as raw:
        raw.execute("CREATE TABLE photos (id INTEGER)")
    with pytest.raises(SessionDatabaseError, match="of something else \\(tables: photos\\)"):
        SessionStore(db)
    with sqlite3.connect(db) as raw:
        assert {r[0] for r in raw.execute("SELECT name FROM sqlite_master")} == {"photos"}
        assert raw.execute("PRAGMA journal_mode").fetchone()[0] == "delete"  # not even switched to WAL


def test_a_file_with_our_version_but_not_our_tables_is_refused(db):
    db.parent.mkdir(parents=True)
    with sqlite3.connect(db) as raw:
        raw.execute("CREATE TABLE sessions (id INTEGER)")
        raw.execute("PRAGMA user_version = 1")
    with pytest.raises(SessionDatabaseError, match="not a labyrinth sessions database: schema 1 without the table"):
        SessionStore(db)


def test_a_locked_database_is_an_error_after_the_busy_timeout(db):
    with SessionStore(db) as store:
        sid = store.create(CONFIG, IDS, None)
    holder = sqlite3.connect(db, isolation_level=None)
    holder.execute("BEGIN EXCLUSIVE")
    try:
        with SessionStore(db, busy_seconds=0.2) as store:
            assert [r.id for r in store.list()] == [sid]  # WAL: readers go on while a writer holds the file
            start = time.monotonic()
            with pytest.raises(SessionDatabaseError, match=f"^{db} is locked by another process \\(waited 0.2 s\\)"):
                store.create(CONFIG, IDS, None)
            assert 0.15 < time.monotonic() - start < 3
    finally:
        holder.execute("ROLLBACK")
        holder.close()


def test_a_locked_new_database_is_an_error_at_open(db):
    db.parent.mkdir(parents=True)
    holder = sqlite3.connect(db, isolation_level=None)  # a rollback-journal file: an exclusive lock stops readers
    holder.execute("BEGIN EXCLUSIVE")
    try:
        with pytest.raises(SessionDatabaseError, match="is locked by another process"):
            SessionStore(db, busy_seconds=0.1)
    finally:
        holder.execute("ROLLBACK")
        holder.close()
    SessionStore(db).close()  # free again: it opens


# -- several processes at once ----------------------------------------------------------------
def test_of_stores_claiming_one_session_at_once_exactly_one_wins(db):
    with SessionStore(db) as store:
        sids = [store.create(CONFIG, IDS, None) for _ in range(5)]
    contenders = 6
    wins: dict[int, list[str]] = {sid: [] for sid in sids}
    errors: list[BaseException] = []
    barrier = threading.Barrier(contenders)

    def contend(n: int) -> None:
        try:
            with SessionStore(db) as mine:  # each thread its own connection, as each process has
                for sid in sids:
                    barrier.wait()
                    if mine.claim(sid, f"host:{n}"):
                        wins[sid].append(f"host:{n}")
        except BaseException as exc:  # noqa: BLE001 - reported below
            errors.append(exc)

    threads = [threading.Thread(target=contend, args=(n,)) for n in range(contenders)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []
    with SessionStore(db) as store:
        for sid in sids:
            assert len(wins[sid]) == 1
            assert store.get(sid).owner == wins[sid][0]


def test_stores_opening_a_new_file_at_once_all_succeed(db):
    created: list[int] = []
    errors: list[BaseException] = []
    barrier = threading.Barrier(6)

    def open_and_create() -> None:
        try:
            barrier.wait()
            with SessionStore(db) as mine:
                created.append(mine.create(CONFIG, IDS, None))
        except BaseException as exc:  # noqa: BLE001 - reported below
            errors.append(exc)

    threads = [threading.Thread(target=open_and_create) for _ in range(6)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []
    with SessionStore(db) as store:
        assert sorted(created) == [r.id for r in store.list()] == list(range(1, 7))


def test_a_store_is_its_threads_own(store):
    sid = store.create(CONFIG, IDS, None)
    failures: list[BaseException] = []
    thread = threading.Thread(target=lambda: _catch(failures, lambda: store.get(sid)))
    thread.start()
    thread.join()
    assert len(failures) == 1 and isinstance(failures[0], sqlite3.ProgrammingError)  # a bug, not a bad file


def _catch(into: list[BaseException], call) -> None:
    try:
        call()
    except BaseException as exc:  # noqa: BLE001 - the caller looks at it
        into.append(exc)


def test_a_second_store_sees_the_first_ones_writes(db):
    with SessionStore(db) as a, SessionStore(db) as b:
        sid = a.create(CONFIG, IDS, None)
        assert a.claim(sid, "h:1") and not b.claim(sid, "h:2")
        b.request(sid, "pause")
        assert a.requested(sid) == "pause"


CLAIMER = """
import sys
from labyrinth_core.sessions.store import SessionStore
db, me, n = sys.argv[1], sys.argv[2], int(sys.argv[3])
with SessionStore(db) as store:
    print("ready", flush=True)
    sys.stdin.readline()  # go: both claim at once
    print(" ".join(str(sid) for sid in range(n, 0, -1) if store.claim(sid, me)), flush=True)  # from the other end
"""


def test_two_processes_claiming_the_same_sessions_never_both_win(db):
    n = 60
    with SessionStore(db) as store:
        for _ in range(n):
            store.create(CONFIG, IDS, None)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    child = subprocess.Popen(
        [sys.executable, "-c", CLAIMER, str(db), "proc:child", str(n)],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    try:
        assert child.stdout.readline().strip() == "ready", child.stderr.read()
        with SessionStore(db) as mine:
            child.stdin.write("go\n")
            child.stdin.flush()
            ours = {sid for sid in range(1, n + 1) if mine.claim(sid, "proc:parent")}
        out, err = child.communicate(timeout=60)
        assert child.returncode == 0, err
    finally:
        if child.poll() is None:
            child.kill()
    theirs = {int(x) for x in out.split()}
    assert ours.isdisjoint(theirs) and ours | theirs == set(range(1, n + 1))
    with SessionStore(db) as store:
        owners = {r.id: r.owner for r in store.list()}
    assert all(owners[sid] == ("proc:parent" if sid in ours else "proc:child") for sid in owners)
