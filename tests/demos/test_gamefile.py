"""The game file format: round trip, every rejection, atomic and reproducible writes."""

from __future__ import annotations

import json
import os
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

from labyrinth_core import BoardState, Event, Game, GameRules, load_maze
from labyrinth_core.demos.gamefile import (
    GAME_FORMAT_VERSION,
    GameMeta,
    IntentSpan,
    StartState,
    load_game,
    save_game,
)
from labyrinth_core.errors import GameFileError

CREATED = "2025-01-31T12:00:00+00:00"


# `maze` and `falls_game` come from tests/conftest.py.


@pytest.fixture(scope="module")
def goal_game(maze):
    """A game started next to the goal: completes within a few steps."""
    game = Game(maze, GameRules(max_game_seconds=5))
    gx, gy = maze.goal.centre
    start = BoardState(position=(gx + 0.008, gy))
    game.reset(start)
    while not game.done:
        game.step(-0.05, 0.0)
    assert game.completed
    return game, StartState(position=start.position)


def _meta(game, **kw):
    return GameMeta.for_game(game, "teacher:7", created=CREATED, **kw)


def _raw_arrays(game) -> dict[str, np.ndarray]:
    return game.recording.arrays()


def _write_raw(path: Path, arrays: dict, meta: dict | bytes | None) -> Path:
    """A file written without save_game's checks, to hold exactly one fault."""
    payload = dict(arrays)
    if meta is not None:
        blob = meta if isinstance(meta, bytes) else json.dumps(meta).encode()
        payload["meta"] = np.frombuffer(blob, dtype=np.uint8)
    with open(path, "wb") as fh:
        np.savez_compressed(fh, **payload)
    return path


def _meta_dict(game) -> dict:
    return json.loads(_meta(game).model_dump_json())


# -- round trip ------------------------------------------------------------------------------
def test_round_trip_identical_arrays_and_metadata(tmp_path, falls_game):
    meta = _meta(falls_game, notes={"why": "test"})
    path = save_game(tmp_path / "g.npz", falls_game, meta)
    loaded = load_game(path, falls_game.maze)
    original = _raw_arrays(falls_game)
    assert set(loaded.arrays) == set(original)
    for key, arr in original.items():
        assert loaded.arrays[key].dtype == arr.dtype
        assert np.array_equal(loaded.arrays[key], arr), key
    assert loaded.meta == meta
    assert loaded.id == "g" and loaded.steps == falls_game.steps
    assert list(loaded.steps_with(Event.HOLE)) == list(np.flatnonzero(original["events"] & 1))
    with pytest.raises(ValueError):
        loaded.position[0, 0] = 1.0  # a loaded record is read-only


def test_round_trip_completed_game_with_start_and_intent(tmp_path, goal_game):
    game, start = goal_game
    intent = [IntentSpan(start=0, end=game.steps, label="guide")]
    meta = _meta(game, start=start, intent=intent)
    loaded = load_game(save_game(tmp_path / "goal.npz", game, meta))
    assert loaded.meta == meta and loaded.meta.result.completed
    assert loaded.events[-1] & Event.GOAL
    assert loaded.meta.start.position == start.position


def test_file_is_plain_numpy_without_pickle(tmp_path, falls_game):
    path = save_game(tmp_path / "g.npz", falls_game, _meta(falls_game))
    with np.load(path, allow_pickle=False) as npz:
        assert sorted(npz.files) == sorted(["time", "command", "tilt", "position", "velocity", "events", "meta"])
        meta = json.loads(npz["meta"].tobytes().decode("utf-8"))
        assert meta["format_version"] == GAME_FORMAT_VERSION and meta["player"] == "teacher:7"
        assert npz["time"][0] == pytest.approx(1 / 60)


def test_same_game_gives_identical_bytes_at_another_time(tmp_path, falls_game, monkeypatch):
    meta = _meta(falls_game)
    a = save_game(tmp_path / "a.npz", falls_game, meta).read_bytes()
    later = time.time() + 86400 * 400
    real_localtime = time.localtime
    monkeypatch.setattr(time, "time", lambda: later)  # as if saved 400 days later (zip entries carry dates)
    monkeypatch.setattr(time, "localtime", lambda secs=None: real_localtime(later if secs is None else secs))
    b = save_game(tmp_path / "b.npz", falls_game, meta).read_bytes()
    assert a == b


# -- rejections --------------------------------------------------------------------------------
def test_rejects_other_maze_geometry(tmp_path, falls_game):
    path = save_game(tmp_path / "g.npz", falls_game, _meta(falls_game))
    with pytest.raises(GameFileError, match="recorded on maze 'brio-medium'.*not on 'brio-easy'"):
        load_game(path, load_maze("brio-easy"))


def test_rejects_newer_format_version(tmp_path, falls_game):
    meta = _meta_dict(falls_game)
    meta["format_version"] = GAME_FORMAT_VERSION + 1
    meta["something_new"] = True  # a newer file may carry fields this version does not know
    path = _write_raw(tmp_path / "new.npz", _raw_arrays(falls_game), meta)
    with pytest.raises(GameFileError, match="format version 2 is newer than this software reads"):
        load_game(path)


@pytest.mark.parametrize("key", ["time", "command", "tilt", "position", "velocity", "events"])
def test_rejects_missing_array(tmp_path, falls_game, key):
    arrays = _raw_arrays(falls_game)
    del arrays[key]
    path = _write_raw(tmp_path / "m.npz", arrays, _meta_dict(falls_game))
    with pytest.raises(GameFileError, match=f"missing array\\(s\\) {key}"):
        load_game(path)


def test_rejects_missing_meta(tmp_path, falls_game):
    path = _write_raw(tmp_path / "m.npz", _raw_arrays(falls_game), None)
    with pytest.raises(GameFileError, match="missing the 'meta' record"):
        load_game(path)


@pytest.mark.parametrize(
    "key, bad, expect",
    [
        ("position", lambda a: np.zeros((len(a), 3)), "'position' has shape"),
        ("command", lambda a: a[:-1], "'command' has shape"),
        ("events", lambda a: a[:-3], "'events' has shape"),
        ("time", lambda a: a.reshape(-1, 1), "'time' has shape"),
        ("time", lambda a: np.float64(1.0), "'time' has shape"),
        ("tilt", lambda a: a.astype(np.float32), "'tilt' has dtype float32"),
        ("events", lambda a: a.astype(np.int64), "'events' has dtype int64"),
    ],
)
def test_rejects_misshaped_arrays(tmp_path, falls_game, key, bad, expect):
    arrays = _raw_arrays(falls_game)
    arrays[key] = bad(arrays[key])
    path = _write_raw(tmp_path / "s.npz", arrays, _meta_dict(falls_game))
    with pytest.raises(GameFileError, match=expect):
        load_game(path)


@pytest.mark.parametrize("key", ["time", "command", "tilt", "position", "velocity"])
def test_rejects_nan(tmp_path, falls_game, key):
    arrays = _raw_arrays(falls_game)
    arrays[key] = arrays[key].copy()
    arrays[key][40] = np.nan
    path = _write_raw(tmp_path / "nan.npz", arrays, _meta_dict(falls_game))
    with pytest.raises(GameFileError, match=f"'{key}' contains NaN or infinite values \\(first at step 40\\)"):
        load_game(path)


@pytest.mark.parametrize("fault", ["repeat", "backwards"])
def test_rejects_time_that_does_not_increase(tmp_path, falls_game, fault):
    arrays = _raw_arrays(falls_game)
    t = arrays["time"].copy()
    t[101] = t[100] if fault == "repeat" else t[99]
    arrays["time"] = t
    path = _write_raw(tmp_path / "t.npz", arrays, _meta_dict(falls_game))
    with pytest.raises(GameFileError, match="time does not increase at step 101"):
        load_game(path)


@pytest.mark.parametrize("fraction", [0.0, 0.1, 0.5, 0.9, 0.999])
def test_rejects_truncated_file(tmp_path, falls_game, fraction):
    raw = save_game(tmp_path / "g.npz", falls_game, _meta(falls_game)).read_bytes()
    cut = tmp_path / "cut.npz"
    cut.write_bytes(raw[: int(len(raw) * fraction)])
    with pytest.raises(GameFileError, match="truncated or corrupted"):
        load_game(cut)


def test_rejects_corrupted_member_data(tmp_path, falls_game):
    path = save_game(tmp_path / "g.npz", falls_game, _meta(falls_game))
    raw = path.read_bytes()
    with zipfile.ZipFile(path) as zf:
        infos = zf.infolist()
    for info in infos:  # one flipped bit in the middle of each member's compressed data
        name_len = int.from_bytes(raw[info.header_offset + 26 : info.header_offset + 28], "little")
        extra_len = int.from_bytes(raw[info.header_offset + 28 : info.header_offset + 30], "little")
        at = info.header_offset + 30 + name_len + extra_len + info.compress_size // 2
        bad = bytearray(raw)
        bad[at] ^= 0x10
        damaged = tmp_path / f"bad-{info.filename}"
        damaged.write_bytes(bytes(bad))
        with pytest.raises(GameFileError, match="truncated or corrupted"):
            load_game(damaged)


def test_rejects_random_bytes_and_empty_and_folder(tmp_path):
    junk = tmp_path / "junk.npz"
    junk.write_bytes(np.random.default_rng(0).bytes(4000))
    empty = tmp_path / "empty.npz"
    empty.write_bytes(b"")
    for p in (junk, empty):
        with pytest.raises(GameFileError, match="truncated or corrupted"):
            load_game(p)
    with pytest.raises(GameFileError, match="is a folder"):
        load_game(tmp_path)
    with pytest.raises(GameFileError, match="no such game file"):
        load_game(tmp_path / "missing.npz")


def test_rejects_pickled_objects(tmp_path, falls_game):
    arrays = _raw_arrays(falls_game)
    arrays["velocity"] = np.array([object()] * len(arrays["time"]), dtype=object)
    path = tmp_path / "obj.npz"
    payload = {**arrays, "meta": np.frombuffer(json.dumps(_meta_dict(falls_game)).encode(), dtype=np.uint8)}
    np.savez_compressed(path, **payload)  # numpy pickles object arrays
    with pytest.raises(GameFileError, match="Python objects"):
        load_game(path)


def test_rejects_bad_metadata(tmp_path, falls_game):
    arrays = _raw_arrays(falls_game)
    with pytest.raises(GameFileError, match="'meta' record is not valid JSON"):
        load_game(_write_raw(tmp_path / "a.npz", arrays, b"{not json"))
    meta = _meta_dict(falls_game)
    meta["player"] = "someone"
    with pytest.raises(GameFileError, match="bad metadata at player"):
        load_game(_write_raw(tmp_path / "b.npz", arrays, meta))
    meta = _meta_dict(falls_game)
    meta["created"] = "2025-01-31T12:00:00"
    with pytest.raises(GameFileError, match="bad metadata at created: .*no time zone"):
        load_game(_write_raw(tmp_path / "c.npz", arrays, meta))
    meta = _meta_dict(falls_game)
    meta["colour"] = "red"
    with pytest.raises(GameFileError, match="bad metadata at colour: unknown field"):
        load_game(_write_raw(tmp_path / "d.npz", arrays, meta))


def test_rejects_arrays_that_contradict_the_result(tmp_path, falls_game):
    meta = _meta_dict(falls_game)
    arrays = _raw_arrays(falls_game)
    ev = arrays["events"].copy()
    ev[np.flatnonzero(ev & 1)[0]] = 0  # hide one hole fall
    with pytest.raises(GameFileError, match="hole falls, events show"):
        load_game(_write_raw(tmp_path / "a.npz", {**arrays, "events": ev}, meta))
    ev = arrays["events"].copy()
    ev[5] = 4  # a goal in the middle of an unfinished game
    with pytest.raises(GameFileError, match="completed=False, but the goal event"):
        load_game(_write_raw(tmp_path / "b.npz", {**arrays, "events": ev}, meta))
    ev = arrays["events"].copy()
    ev[5] = 64
    with pytest.raises(GameFileError, match="unknown bits"):
        load_game(_write_raw(tmp_path / "c.npz", {**arrays, "events": ev}, meta))
    meta["result"]["steps"] += 1
    with pytest.raises(GameFileError, match="steps, arrays have"):
        load_game(_write_raw(tmp_path / "d.npz", arrays, meta))


def test_save_refuses_inconsistent_or_bad_games(tmp_path, falls_game):
    arrays = _raw_arrays(falls_game)
    arrays["position"] = arrays["position"].copy()
    arrays["position"][3] = np.inf
    with pytest.raises(GameFileError, match="NaN or infinite"):
        save_game(tmp_path / "x.npz", arrays, _meta(falls_game))
    with pytest.raises(ValueError, match="intent span ends at step"):
        _meta(falls_game, intent=[IntentSpan(start=0, end=falls_game.steps + 1, label="guide")])
    with pytest.raises(ValueError, match="overlap"):
        _meta(falls_game, intent=[IntentSpan(start=0, end=10, label="a"), IntentSpan(start=5, end=20, label="b")])
    assert not list(tmp_path.iterdir())


# -- atomic writes -------------------------------------------------------------------------------
def _crash_after_partial_write(*args, **kwargs):
    fh = args[0]
    fh.write(b"PK\x03\x04 half a zip")
    raise RuntimeError("simulated crash mid-write")


@pytest.mark.parametrize("existing", [False, True])
def test_crash_mid_write_leaves_no_file_and_keeps_the_old_one(tmp_path, falls_game, monkeypatch, existing):
    target = tmp_path / "g.npz"
    before = None
    if existing:
        before = save_game(target, falls_game, _meta(falls_game)).read_bytes()
    monkeypatch.setattr(np, "savez_compressed", _crash_after_partial_write)
    with pytest.raises(RuntimeError, match="simulated crash"):
        save_game(target, falls_game, _meta(falls_game, notes={"v": "2"}))
    monkeypatch.undo()
    assert [p.name for p in tmp_path.iterdir()] == (["g.npz"] if existing else [])
    if existing:
        assert target.read_bytes() == before
        assert load_game(target).meta.notes == {}


def test_crash_at_rename_cleans_up(tmp_path, falls_game, monkeypatch):
    target = tmp_path / "g.npz"
    before = save_game(target, falls_game, _meta(falls_game)).read_bytes()

    def fail(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", fail)
    with pytest.raises(GameFileError, match="cannot write .*No space left"):
        save_game(target, falls_game, _meta(falls_game, notes={"v": "2"}))
    monkeypatch.undo()
    assert [p.name for p in tmp_path.iterdir()] == ["g.npz"]
    assert target.read_bytes() == before


def test_interrupt_mid_write_cleans_up(tmp_path, falls_game, monkeypatch):
    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(np, "savez_compressed", interrupted)
    with pytest.raises(KeyboardInterrupt):
        save_game(tmp_path / "g.npz", falls_game, _meta(falls_game))
    assert list(tmp_path.iterdir()) == []


def test_no_overwrite_mode_never_replaces(tmp_path, falls_game):
    target = save_game(tmp_path / "g.npz", falls_game, _meta(falls_game))
    before = target.read_bytes()
    with pytest.raises(GameFileError, match="already exists"):
        save_game(target, falls_game, _meta(falls_game, notes={"v": "2"}), overwrite=False)
    assert target.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["g.npz"]
    fresh = save_game(tmp_path / "h.npz", falls_game, _meta(falls_game), overwrite=False)
    assert load_game(fresh).meta == load_game(target).meta


def test_written_file_is_readable_by_others(tmp_path, falls_game):
    path = save_game(tmp_path / "g.npz", falls_game, _meta(falls_game))
    umask = os.umask(0)
    os.umask(umask)
    assert path.stat().st_mode & 0o777 == 0o666 & ~umask
