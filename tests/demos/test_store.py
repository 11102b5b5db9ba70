"""The demonstration store: save, list, filter, load, delete by id; bad files skipped and reported."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from labyrinth_core import GameRules, load_maze, run_game
from labyrinth_core.demos.gamefile import GameMeta, save_game
from labyrinth_core.demos.store import DemoStore, default_demos_dir, player_matches
from labyrinth_core.errors import GameFileError
from labyrinth_core.policies import ConstantPolicy, RandomPolicy

CREATED = "2025-01-31T12:00:00+00:00"
SHORT = GameRules(max_game_seconds=5)


@pytest.fixture(scope="module")
def games():
    medium, easy = load_maze("brio-medium"), load_maze("brio-easy")
    return {
        "medium": run_game(medium, RandomPolicy(0.01), seed=0, rules=SHORT),
        "medium2": run_game(medium, RandomPolicy(0.01), seed=1, rules=SHORT),
        "easy": run_game(easy, ConstantPolicy(0.0, 0.0), rules=SHORT),
    }


def _meta(game, player: str = "teacher:1", created: str = CREATED) -> GameMeta:
    return GameMeta.for_game(game, player, created=created)


@pytest.fixture
def store(tmp_path, games) -> DemoStore:
    s = DemoStore(tmp_path / "demos")
    s.save(games["medium"], _meta(games["medium"], "teacher:1"), "t1")
    s.save(games["medium2"], _meta(games["medium2"], "teacher:12"), "t12")
    s.save(games["medium"], _meta(games["medium"], "human:ann"), "ann-1")
    s.save(games["easy"], _meta(games["easy"], "human:ann"), "ann-easy")
    return s


def test_default_root_is_the_repository_demos_folder():
    assert default_demos_dir() == Path(__file__).resolve().parents[2] / "demos"
    assert DemoStore().root == default_demos_dir()


def test_files_live_under_maze_folders(store):
    assert (store.root / "brio-medium" / "t1.npz").is_file()
    assert (store.root / "brio-easy" / "ann-easy.npz").is_file()
    assert store.mazes() == ["brio-easy", "brio-medium"]


def test_list_and_filter_by_maze_and_player(store):
    assert [e.id for e in store.list()] == ["ann-easy", "ann-1", "t1", "t12"]
    assert [e.id for e in store.list(maze="brio-medium")] == ["ann-1", "t1", "t12"]
    assert [e.id for e in store.list(maze="brio-easy")] == ["ann-easy"]
    assert [e.id for e in store.list(maze="brio-hard")] == []
    assert [e.id for e in store.list(player="teacher:1")] == ["t1"]  # not teacher:12
    assert [e.id for e in store.list(player="teacher")] == ["t1", "t12"]
    assert [e.id for e in store.list(player="human:")] == ["ann-easy", "ann-1"]
    assert [e.id for e in store.list(maze="brio-medium", player="human:ann")] == ["ann-1"]
    assert store.list(player="agent") == []
    entry = store.list(maze="brio-easy")[0]
    assert entry.maze == "brio-easy" and entry.meta.player == "human:ann"


def test_player_matching_rules():
    assert player_matches("teacher:3", None)
    assert player_matches("teacher:3", "teacher")
    assert not player_matches("teacher:3", "teacher:33")
    assert player_matches("human:Ann Lee", "human:")
    assert not player_matches("human:ann", "hum")


def test_load_by_id_checks_geometry(store, games):
    g = store.load("t12")
    assert g.id == "t12" and g.meta.player == "teacher:12"
    assert np.array_equal(g.position, games["medium2"].recording.arrays()["position"])
    assert store.load("t12", load_maze("brio-medium")).meta == g.meta
    assert store.load("ann-easy", "brio-easy").meta.maze == "brio-easy"
    with pytest.raises(GameFileError, match="no demonstration 't12' for maze 'brio-easy'"):
        store.load("t12", load_maze("brio-easy"))
    with pytest.raises(GameFileError, match="no demonstration 'nope' for any maze"):
        store.load("nope")


def test_ambiguous_id_needs_the_maze(store, games):
    store.save(games["easy"], _meta(games["easy"]), "t1")
    with pytest.raises(GameFileError, match="exists for several mazes"):
        store.load("t1")
    assert store.load("t1", "brio-easy").meta.maze == "brio-easy"
    assert store.load("t1", "brio-medium").meta.maze == "brio-medium"


def test_save_new_ids_and_overwrite(store, games):
    game = games["medium"]
    a = store.save(game, _meta(game, "human:bob"))
    b = store.save(game, _meta(game, "human:bob"))
    assert a.id == "human-bob-2025-01-31T120000Z" and b.id == a.id + "-2"
    with pytest.raises(GameFileError, match="already exists"):
        store.save(game, _meta(game, "human:carl"), "t1")
    assert store.load("t1", "brio-medium").meta.player == "teacher:1"
    store.save(game, _meta(game, "human:carl"), "t1", overwrite=True)
    assert store.load("t1", "brio-medium").meta.player == "human:carl"


def test_save_refuses_a_changed_builtin_geometry(tmp_path):
    medium = load_maze("brio-medium")
    moved = medium.model_copy(update={"start": (medium.start[0] - 0.002, medium.start[1])})
    assert moved.name == medium.name and moved.geometry_hash() != medium.geometry_hash()
    game = run_game(moved, ConstantPolicy(0.0, 0.0), rules=SHORT)
    with pytest.raises(GameFileError, match="is not the built-in 'brio-medium'"):
        DemoStore(tmp_path).save(game, _meta(game))
    assert not (tmp_path / "brio-medium").exists()


@pytest.mark.parametrize("bad_id", ["", "../t1", "a b", "-x", "x.npz", "a/b", "x" * 81])
def test_id_validation(store, games, bad_id):
    with pytest.raises(GameFileError, match="bad demonstration id"):
        store.load(bad_id)
    with pytest.raises(GameFileError, match="bad demonstration id"):
        store.delete(bad_id)
    with pytest.raises(GameFileError, match="bad demonstration id"):
        store.save(games["medium"], _meta(games["medium"]), bad_id)


def test_bad_maze_folder_names(store):
    for name in ("../x", ".hidden", "a/b", ""):
        with pytest.raises(GameFileError, match="cannot be a store folder"):
            store.list(maze=name) if name else store.folder(name)


def test_delete(store):
    path = store.delete("t12")
    assert not path.exists()
    assert [e.id for e in store.list(maze="brio-medium")] == ["ann-1", "t1"]
    with pytest.raises(GameFileError, match="no demonstration 't12'"):
        store.delete("t12")


def test_bad_files_are_skipped_by_list_and_reported_by_validate(store, games):
    folder = store.root / "brio-medium"
    (folder / "junk.npz").write_bytes(b"not a zip at all")
    raw = (folder / "t1.npz").read_bytes()
    (folder / "cut.npz").write_bytes(raw[: len(raw) // 2])
    save_game(folder / "misfiled.npz", games["easy"], _meta(games["easy"]))  # a brio-easy game
    (folder / ".tmp-left.npz").write_bytes(raw)  # not a valid id
    (folder / "notes.txt").write_text("ignored: not a game file")
    (store.root / "loose.npz").write_bytes(raw)  # not under a maze folder
    assert [e.id for e in store.list(maze="brio-medium")] == ["ann-1", "t1", "t12"]
    bad = {b.path.name: b.reason for b in store.validate()}
    assert set(bad) == {"junk.npz", "cut.npz", "misfiled.npz", ".tmp-left.npz", "loose.npz"}
    assert "not filed under a maze folder" in bad["loose.npz"]
    assert "truncated or corrupted" in bad["junk.npz"] and "truncated or corrupted" in bad["cut.npz"]
    assert "not on 'brio-medium'" in bad["misfiled.npz"]
    assert "not a valid demonstration id" in bad[".tmp-left.npz"]
    assert store.validate(maze="brio-easy") == []
    with pytest.raises(GameFileError):
        store.list(skip_bad=False)


def test_file_played_on_other_maze_name_with_same_folder(tmp_path, games):
    """A game whose metadata names another maze than its folder is misfiled even if the geometry matches."""
    medium = load_maze("brio-medium")
    store = DemoStore(tmp_path)
    game = games["medium"]
    meta = _meta(game).model_copy(update={"maze": "my-copy"})
    save_game(tmp_path / "brio-medium" / "x.npz", game, meta)
    assert store.list() == []
    (reason,) = [b.reason for b in store.validate()]
    assert "played on maze 'my-copy' but filed under brio-medium/" in reason
    with pytest.raises(GameFileError, match="filed under brio-medium/"):
        store.load("x", medium)


def test_empty_or_missing_root(tmp_path):
    store = DemoStore(tmp_path / "nothing-here")
    assert store.list() == [] and store.validate() == [] and store.mazes() == []
