"""`labyrinth demos ...`: each command, the --json contracts, user mistakes exit 2 with one line."""

from __future__ import annotations

import io
import json
import statistics

import numpy as np
import pytest

from labyrinth_core import BoardState, Game, GameRules, load_maze, run_game
from labyrinth_core.cli.main import main
from labyrinth_core.demos.gamefile import GameMeta, StartState, load_game
from labyrinth_core.demos.store import DemoStore
from labyrinth_core.policies import RandomPolicy

CREATED = "2025-01-31T12:00:00+00:00"
STATS_KEYS = {
    "games",
    "completed",
    "hole_falls",
    "resets",
    "time_mean",
    "time_std",
    "time_min",
    "time_median",
    "time_max",
}


@pytest.fixture(scope="module")
def games():
    medium = load_maze("brio-medium")
    out = {
        "r1": run_game(medium, RandomPolicy(0.02), seed=1, rules=GameRules(max_game_seconds=25)),
        "r2": run_game(medium, RandomPolicy(0.01), seed=2, rules=GameRules(max_game_seconds=5)),
        "easy": run_game(load_maze("brio-easy"), RandomPolicy(0.01), seed=0, rules=GameRules(max_game_seconds=5)),
    }
    goal = Game(medium, GameRules(max_game_seconds=5))
    gx, gy = medium.goal.centre
    goal.reset(BoardState(position=(gx + 0.008, gy)))
    while not goal.done:
        goal.step(-0.05, 0.0)
    out["goal"] = goal
    return out


@pytest.fixture
def demos(tmp_path, games):
    store = DemoStore(tmp_path / "demos")
    for gid, player in (("r1", "teacher:1"), ("r2", "teacher:2"), ("easy", "human:ann")):
        store.save(games[gid], GameMeta.for_game(games[gid], player, created=CREATED), gid)
    g = games["goal"]
    start = StartState(position=(g.maze.goal.centre[0] + 0.008, g.maze.goal.centre[1]))
    store.save(g, GameMeta.for_game(g, "human:bob", created=CREATED, start=start), "goal")
    return store


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def one_line_error(code: int, err: str, text: str) -> None:
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("labyrinth: error: ") and text in err, err
    assert "Traceback" not in err


def test_help_for_every_action(capsys):
    for action in ("list", "show", "validate", "stats", "delete", "replay"):
        with pytest.raises(SystemExit) as exc:
            main(["demos", action, "--help"])
        assert exc.value.code == 0
        assert "--demos-dir" in capsys.readouterr().out


def test_list_text_and_json(capsys, demos):
    d = str(demos.root)
    code, out, err = run(capsys, "demos", "list", "--demos-dir", d)
    assert code == 0 and err == ""
    assert [line.split()[0] for line in out.splitlines()[1:-1]] == ["easy", "goal", "r1", "r2"]
    assert out.splitlines()[-1] == "4 games"
    code, out, _ = run(
        capsys, "demos", "list", "--demos-dir", d, "--maze", "brio-medium", "--player", "teacher", "--json"
    )
    rows = json.loads(out)
    assert code == 0 and [r["id"] for r in rows] == ["r1", "r2"]
    assert set(rows[0]) >= {
        "id",
        "maze",
        "player",
        "completed",
        "time",
        "play_time",
        "hole_falls",
        "resets",
        "steps",
        "created",
        "path",
    }
    r1 = demos.load("r1").meta.result
    assert rows[0]["hole_falls"] == r1.hole_falls and rows[0]["time"] == r1.time and rows[0]["maze"] == "brio-medium"
    code, out, _ = run(capsys, "demos", "list", "--demos-dir", d, "--player", "agent")
    assert code == 0 and out.startswith("no games by agent")


def test_list_skips_bad_files_and_says_so(capsys, demos):
    (demos.root / "brio-medium" / "junk.npz").write_bytes(b"junk")
    code, out, err = run(capsys, "demos", "list", "--demos-dir", str(demos.root), "--json")
    assert code == 0 and len(json.loads(out)) == 4
    assert "skipped 1 unreadable game file: " in err and "junk.npz" in err and err.count("\n") == 1


def test_show_text_json_and_png(capsys, demos, tmp_path):
    d = str(demos.root)
    code, out, _ = run(capsys, "demos", "show", "r1", "--demos-dir", d)
    meta = demos.load("r1").meta
    assert code == 0 and "played by teacher:1" in out
    assert out.count("hole fall at") == meta.result.hole_falls > 0
    code, out, _ = run(capsys, "demos", "show", "goal", "--demos-dir", d, "--json")
    data = json.loads(out)
    assert code == 0 and data["id"] == "goal" and data["result"]["completed"] is True
    assert (
        GameMeta.model_validate({k: v for k, v in data.items() if k not in ("id", "path", "steps")})
        == demos.load("goal").meta
    )
    png = tmp_path / "pics" / "r1.png"
    code, out, _ = run(capsys, "demos", "show", "r1", "--demos-dir", d, "--png", str(png))
    assert code == 0 and f"wrote {png}" in out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000
    path = demos.root / "brio-easy" / "easy.npz"  # by path, not id
    code, out, _ = run(capsys, "demos", "show", str(path))
    assert code == 0 and "played by human:ann" in out


def test_validate_store_paths_and_json(capsys, demos, tmp_path):
    d = str(demos.root)
    code, out, _ = run(capsys, "demos", "validate", "--demos-dir", d)
    assert code == 0 and "4 of 4 game files ok" in out
    folder = demos.root / "brio-medium"
    raw = (folder / "r1.npz").read_bytes()
    (folder / "cut.npz").write_bytes(raw[:1000])
    (folder / "junk.npz").write_bytes(b"junk")
    code, out, _ = run(capsys, "demos", "validate", "--demos-dir", d)
    bad_lines = [line for line in out.splitlines() if line.startswith("BAD ")]
    assert code == 1 and len(bad_lines) == 2 and "4 of 6 game files ok" in out
    assert any("cut.npz" in line and "truncated or corrupted" in line for line in bad_lines)
    code, out, _ = run(capsys, "demos", "validate", "--demos-dir", d, "--json")
    data = json.loads(out)
    assert code == 1 and data["checked"] == 6 and data["ok"] == 4
    assert sorted(b["path"].rsplit("/", 1)[1] for b in data["bad"]) == ["cut.npz", "junk.npz"]
    good = str(folder / "r1.npz")
    code, out, _ = run(capsys, "demos", "validate", good)
    assert code == 0 and "1 of 1 game file ok" in out
    code, out, _ = run(capsys, "demos", "validate", good, str(tmp_path / "missing.npz"), str(demos.root / "brio-easy"))
    assert code == 1 and "no such game file" in out and "2 of 3 game files ok" in out
    code, out, _ = run(capsys, "demos", "validate", good, "--maze", "brio-easy")
    assert code == 1 and "not on 'brio-easy'" in out


def test_stats_json_contract(capsys, demos):
    code, out, _ = run(capsys, "demos", "stats", "--maze", "brio-medium", "--demos-dir", str(demos.root), "--json")
    s = json.loads(out)
    assert code == 0 and STATS_KEYS <= set(s)
    assert all(not isinstance(v, (dict, list)) for v in s.values())  # flat
    results = [demos.load(i).meta.result for i in ("goal", "r1", "r2")]
    times = [r.time for r in results]
    assert s["games"] == 3 and s["completed"] == 1
    assert s["hole_falls"] == sum(r.hole_falls for r in results) > 0
    assert s["resets"] == sum(r.resets for r in results)
    assert (s["time_min"], s["time_median"], s["time_max"]) == (min(times), statistics.median(times), max(times))
    assert s["time_mean"] == pytest.approx(sum(times) / 3) and s["time_std"] == pytest.approx(float(np.std(times)))
    play = [r.play_time for r in results]
    assert s["play_time_mean"] == pytest.approx(sum(play) / 3) and s["play_time_std"] == pytest.approx(np.std(play))
    assert s["distinct_games"] == 3
    code, out, _ = run(
        capsys,
        "demos",
        "stats",
        "--maze",
        "brio-medium",
        "--demos-dir",
        str(demos.root),
        "--player",
        "teacher:2",
        "--json",
    )
    assert json.loads(out)["games"] == 1
    code, out, _ = run(capsys, "demos", "stats", "--maze", "brio-medium", "--demos-dir", str(demos.root))
    assert code == 0 and "3 games" in out and "1 completed" in out and "median" in out
    line = next(x for x in out.splitlines() if "time (penalties included)" in x)
    mean, std = sum(times) / 3, float(np.std(times))
    assert f"mean {mean:.2f} ± {std:.2f} s (std over the games), min {min(times):.2f} s" in line


def test_stats_and_list_take_a_maze_file(capsys, demos, tmp_path):
    maze = tmp_path / "medium-copy.json"
    maze.write_text(load_maze("brio-medium").to_json())
    d = str(demos.root)
    by_name = json.loads(run(capsys, "demos", "stats", "--maze", "brio-medium", "--demos-dir", d, "--json")[1])
    code, out, err = run(capsys, "demos", "stats", "--maze", str(maze), "--demos-dir", d, "--json")
    assert code == 0 and err == "" and json.loads(out) == by_name
    code, out, err = run(capsys, "demos", "list", "--maze", str(maze), "--demos-dir", d, "--json")
    assert code == 0 and err == "" and [r["id"] for r in json.loads(out)] == ["goal", "r1", "r2"]


def test_delete_with_yes_and_with_prompt(capsys, demos, monkeypatch):
    d = str(demos.root)
    path = demos.path_of("r2")
    monkeypatch.setattr("sys.stdin", io.StringIO("n\n"))
    code, out, _ = run(capsys, "demos", "delete", "r2", "--demos-dir", d)
    assert code == 1 and "not deleted" in out and path.exists()
    monkeypatch.setattr("sys.stdin", io.StringIO(""))  # no answer at all: keep it
    code, out, _ = run(capsys, "demos", "delete", "r2", "--demos-dir", d)
    assert code == 1 and path.exists()
    monkeypatch.setattr("sys.stdin", io.StringIO("y\n"))
    code, out, _ = run(capsys, "demos", "delete", "r2", "--demos-dir", d)
    assert code == 0 and "deleted" in out and not path.exists()
    r1 = demos.root / "brio-medium" / "r1.npz"
    monkeypatch.setattr("sys.stdin", io.StringIO("n\n"))  # --json: the question on stderr, the answer as JSON
    code, out, err = run(capsys, "demos", "delete", "r1", "--demos-dir", d, "--json")
    assert code == 1 and err.startswith(f"delete {r1} (") and r1.exists()
    assert json.loads(out) == {"id": "r1", "maze": "brio-medium", "path": str(r1), "deleted": False}
    code, out, err = run(capsys, "demos", "delete", "r1", "--demos-dir", d, "--yes", "--json")
    assert code == 0 and err == "" and not r1.exists()
    assert json.loads(out) == {"id": "r1", "maze": "brio-medium", "path": str(r1), "deleted": True}
    assert [e.id for e in demos.list()] == ["easy", "goal"]


def test_replay_command(capsys, demos, tmp_path):
    out_html = tmp_path / "out" / "goal.html"
    code, out, _ = run(capsys, "demos", "replay", "goal", "--demos-dir", str(demos.root), "--html", str(out_html))
    assert code == 0 and f"wrote {out_html}" in out
    assert "__VISER_EMBED_DATA__" in out_html.read_text()
    code, out, _ = run(
        capsys, "demos", "replay", "goal", "--demos-dir", str(demos.root), "--html", str(out_html), "--json"
    )
    info = json.loads(out)
    assert code == 0 and info["path"] == str(out_html) and info["fps"] == 30.0
    assert info["frames"] > 0 and info["seconds"] > 0 and info["bytes"] == out_html.stat().st_size


def test_user_mistakes_exit_2_with_one_line(capsys, demos, tmp_path):
    d = str(demos.root)
    cases = [
        (("demos", "show", "nope", "--demos-dir", d), "no demonstration 'nope'"),
        (("demos", "show", "../etc", "--demos-dir", d), "no such game file"),
        (("demos", "show", "bad id!", "--demos-dir", d), "bad demonstration id"),
        (
            ("demos", "show", "r1", "--demos-dir", d, "--maze", "brio-easy"),
            "no demonstration 'r1' for maze 'brio-easy'",
        ),
        (("demos", "show", str(demos.path_of("r1")), "--maze", "brio-easy"), "not on 'brio-easy'"),
        (("demos", "show", "r1", "--demos-dir", d, "--maze", "no-such-maze"), "no maze 'no-such-maze'"),
        (("demos", "list", "--demos-dir", d, "--maze", "../up"), "no maze '../up'"),
        (("demos", "list", "--demos-dir", str(demos.path_of("r1"))), "is a file, not a folder"),
        (("demos", "stats", "--demos-dir", d, "--maze", "brio-hard"), "no usable games for maze 'brio-hard'"),
        (("demos", "delete", "nope", "--demos-dir", d, "--yes"), "no demonstration 'nope'"),
        (
            ("demos", "replay", "r1", "--demos-dir", d, "--html", str(tmp_path / "x.html"), "--fps", "0"),
            "--fps must be",
        ),
        (("demos", "replay", "r1", "--demos-dir", d, "--html", str(tmp_path)), "is a folder"),
    ]
    for argv, text in cases:
        code, _out, err = run(capsys, *argv)
        one_line_error(code, err, text)
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"junk")
    code, _, err = run(capsys, "demos", "show", str(junk))
    one_line_error(code, err, "truncated or corrupted")
    assert load_game(demos.path_of("r1")).meta.player == "teacher:1"  # nothing was harmed


def test_an_id_stored_for_two_mazes_asks_for_the_maze_flag(capsys, demos, games):
    demos.save(games["r2"], GameMeta.for_game(games["r2"], "teacher:2", created=CREATED), "easy")  # also brio-easy's
    d = str(demos.root)
    for argv in (
        ("demos", "show", "easy", "--demos-dir", d),
        ("demos", "delete", "easy", "--demos-dir", d, "--yes"),
        ("segment", "easy", "--demos-dir", d),
    ):
        code, _, err = run(capsys, *argv)
        one_line_error(
            code, err, "demonstration 'easy' exists for several mazes (brio-easy, brio-medium): say which with --maze"
        )
    code, out, _ = run(capsys, "demos", "show", "easy", "--demos-dir", d, "--maze", "brio-easy")
    assert code == 0 and "played by human:ann" in out
