"""Findings 3 and 4, the app's side: the app's demonstration library (shared by every tab) lists
the good games of a folder holding malformed files, a FIFO and a link to /dev/zero, names what it
skipped, never blocks on them, and reads the folder again only when it changed."""

from __future__ import annotations

import pytest

from app.recording import DemoLibrary
from app.replay.panel import skipped_text
from labyrinth_core.demos.store import DemoStore
from labyrinth_core.errors import GameFileError

from .bad_files import DEEP_JSON, make_fifo, returns_within, write_game

HOSTILE_NAME = '<img src=x onerror="document.title=1">.npz'


@pytest.fixture
def library(tmp_path, game, meta, arrays) -> DemoLibrary:
    store = DemoStore(tmp_path / "demos")
    store.save(game, meta, "good-1")
    folder = store.root / "brio-medium"
    write_game(folder / "deep.npz", arrays, DEEP_JSON)
    make_fifo(folder / "fifo.npz")
    (folder / "zero.npz").symlink_to("/dev/zero")
    write_game(folder / HOSTILE_NAME, arrays, "{}")
    return DemoLibrary(store)


def fifo(library: DemoLibrary):
    return library.store.root / "brio-medium" / "fifo.npz"


def test_the_good_games_are_listed_and_the_bad_files_named(library, maze):
    entries, skipped = returns_within(30, lambda: library.listing(maze), fifos=(fifo(library),))
    assert [e.id for e in entries] == ["good-1"]
    assert sorted(b.path.name for b in skipped) == sorted(["deep.npz", "fifo.npz", "zero.npz", HOSTILE_NAME])
    assert library.entries(maze) == entries  # what the Watch and Segmentation pickers are given
    text = skipped_text(skipped)
    assert text.startswith("**Skipped 4 unreadable files**")
    assert "fifo.npz" in text and "FIFO" in text and "zero.npz" in text and "character device" in text
    assert "<img" not in text and '&lt;img src=x onerror="document.title=1"&gt;.npz' in text


def test_the_skipped_list_is_cut_after_five(library, maze, arrays):
    for k in range(3):
        write_game(library.store.root / "brio-medium" / f"bad-{k}.npz", arrays, DEEP_JSON)
    skipped = library.listing(maze).skipped
    assert len(skipped) == 7 and skipped_text(skipped).endswith("- and 2 more")
    assert skipped_text([]) == ""


def test_the_folder_is_scanned_again_only_when_it_changed(library, maze, game, meta, monkeypatch):
    scans = []
    real_scan = library.store.scan
    monkeypatch.setattr(library.store, "scan", lambda *a, **kw: scans.append(1) or real_scan(*a, **kw))
    for _ in range(3):
        library.listing(maze)
    assert len(scans) == 1
    assert library.poll() == []
    library.store.save(game, meta, "good-2")
    assert library.poll() == ["brio-medium"]
    assert [e.id for e in library.entries(maze)] == ["good-2", "good-1"]  # newest first, then by id
    assert len(scans) == 2


@pytest.mark.parametrize("game_id", ["fifo", "zero", "deep"])
def test_opening_a_bad_file_by_id_fails_at_once_in_one_line(library, maze, game_id):
    with pytest.raises(GameFileError) as err:
        returns_within(30, lambda: library.load(game_id, maze), fifos=(fifo(library),))
    message = str(err.value)  # "no demonstration 'fifo'" (not a regular file) or what is wrong with deep.npz
    assert "\n" not in message and (repr(game_id) in message or f"{game_id}.npz" in message)
