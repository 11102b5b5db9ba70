"""A hostile demonstration database: one bad file never breaks a reader; ids and writes hold up."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from labyrinth_core.demos.gamefile import save_game
from labyrinth_core.demos.store import DemoStore, describe_skipped, file_content_hash, inputs_fingerprint
from labyrinth_core.errors import GameFileError

from .bad_files import DEEP_JSON, make_fifo, one_line, returns_within, write_game


@pytest.fixture
def store(tmp_path, game, meta) -> DemoStore:
    s = DemoStore(tmp_path / "demos")
    s.save(game, meta, "good-1")
    s.save(game, meta, "good-2")
    return s


def _bad(store: DemoStore, arrays, meta_dict) -> set[str]:
    """Drop one file of each kind that broke readers into the brio-medium folder."""
    folder = store.root / "brio-medium"
    write_game(folder / "deep.npz", arrays, DEEP_JSON)
    write_game(folder / "long.npz", arrays, '{"format_version": ' + "9" * 5001 + "}")
    make_fifo(folder / "fifo.npz")
    (folder / "zero.npz").symlink_to("/dev/zero")
    (folder / "dir.npz").mkdir()
    return {"deep.npz", "long.npz", "fifo.npz", "zero.npz", "dir.npz"}


def test_readers_skip_every_bad_file_and_say_which(store, arrays, meta_dict):
    names = _bad(store, arrays, meta_dict)
    fifo = store.root / "brio-medium" / "fifo.npz"
    listing = returns_within(30, lambda: store.scan("brio-medium"), fifos=(fifo,))
    assert [e.id for e in listing.entries] == ["good-1", "good-2"]
    assert {b.path.name for b in listing.skipped} == names
    for b in listing.skipped:
        assert one_line(b.reason).startswith(str(b.path)), b.reason
    entries, skipped = listing  # unpacks like the (good, bad) pair it replaces
    assert len(entries) == 2 and len(skipped) == 5
    note = describe_skipped(listing.skipped)
    assert note.startswith("skipped 5 unreadable game files: ") and note.endswith(" and 2 more")

    loaded = returns_within(30, lambda: store.load_games("brio-medium"), fifos=(fifo,))
    assert [g.id for g in loaded.games] == ["good-1", "good-2"] and len(loaded.skipped) == 5
    assert [e.id for e in store.list()] == ["good-1", "good-2"]
    assert {b.path.name for b in store.validate()} == names


def test_load_games_with_a_maze_skips_other_geometry(store, maze, game, meta):
    from labyrinth_core import load_maze

    other = load_maze("brio-easy")
    loaded = store.load_games(maze, player="teacher")
    assert [g.id for g in loaded.games] == ["good-1", "good-2"] and loaded.skipped == []
    folder_as_other = store.load_games(other.model_copy(update={"name": "brio-medium"}))
    assert folder_as_other.games == [] and len(folder_as_other.skipped) == 2
    assert store.load_games(maze, player="human").games == []


def test_an_unlistable_folder_is_reported_not_raised(tmp_path, game, meta, monkeypatch):
    store = DemoStore(tmp_path / "demos")
    store.save(game, meta, "ok")
    locked = store.root / "brio-easy"
    locked.mkdir()
    real_scandir = os.scandir

    def scandir(path):  # what a folder without read permission does (the tests may run as root)
        if Path(path) == locked:
            raise PermissionError(13, "Permission denied", str(path))
        return real_scandir(path)

    monkeypatch.setattr(os, "scandir", scandir)
    listing = store.scan()
    assert [e.id for e in listing.entries] == ["ok"]
    assert [(b.path, b.reason) for b in listing.skipped] == [
        (locked, f"{locked}: cannot list the folder: Permission denied")
    ]


def test_ids_with_a_trailing_newline_are_refused(store):
    for bad in ("good-1\n", "x\n", "a" * 80 + "\n"):
        with pytest.raises(GameFileError, match="bad demonstration id"):
            store.check_id(bad)
    with pytest.raises(GameFileError, match="cannot be a store folder"):
        store.folder("brio-medium\n")


def test_a_racing_writer_takes_the_next_id(store, game, meta, monkeypatch):
    """Two processes saving the same player in the same second: between choosing the id and
    writing, the other process creates that very file. The second save takes the next id."""
    original = DemoStore.new_id
    raced = []

    def new_id_then_lose_the_race(self, m):
        game_id = original(self, m)
        if not raced:
            raced.append(game_id)
            save_game(self.folder(m.maze) / f"{game_id}.npz", game, m, overwrite=False)  # the other process
        return game_id

    monkeypatch.setattr(DemoStore, "new_id", new_id_then_lose_the_race)
    entry = store.save(game, meta)
    assert entry.id == f"{raced[0]}-2"
    assert sorted(e.id for e in store.list()) == sorted(["good-1", "good-2", raced[0], f"{raced[0]}-2"])


def test_contains_tells_outputs_inside_the_database(store, tmp_path):
    inside = store.root / "brio-medium" / "good-1.npz"
    assert store.contains(inside) and store.contains(store.root) and store.contains(store.root / "new" / "x.html")
    assert not store.contains(tmp_path / "replay.html") and not store.contains(tmp_path / "demos-other" / "x")
    link = tmp_path / "link-to-demos"
    link.symlink_to(store.root)
    assert store.contains(link / "brio-medium" / "good-1.npz")  # links resolved
    assert store.contains(store.root / ".." / "demos" / "x.png")


def test_content_hashes_fingerprint_the_inputs(store, game, meta, arrays, meta_dict):
    entries = store.scan().entries
    assert all(len(e.content_hash) == 64 for e in entries)
    assert entries[0].content_hash == file_content_hash(entries[0].path)
    before = inputs_fingerprint(entries)
    assert inputs_fingerprint(reversed(entries)) == before  # order does not matter
    meta2 = meta.model_copy(update={"notes": {"edited": "yes"}})
    store.save(game, meta2, "good-2", overwrite=True)  # same id, other content
    assert inputs_fingerprint(store.scan().entries) != before
    store.delete("good-2")
    assert inputs_fingerprint(store.scan().entries) != before
    saved = store.save(game, meta, "good-3")
    assert saved.content_hash == file_content_hash(saved.path)


def test_the_shipped_database_still_validates():
    store = DemoStore()
    listing = store.scan()
    assert listing.skipped == [] and len(listing.entries) >= 150
