"""`labyrinth practice` end to end, tiny (brio-easy, a few fast games): start, list, show, stop, resume,
export; Ctrl-C in the foreground pauses (twice: at once) and resume goes on to the end; a killed
`practice start` is failed by the next list and resumed; each mistake and each unusable database is
one line, exit 2."""

from __future__ import annotations

import csv
import json
import os
import select
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

from labyrinth_core.cli.main import main
from labyrinth_core.sessions.store import SessionRow, SessionStore
from tests.cli.test_core import one_line_error

ROOT = Path(__file__).resolve().parents[2]
TIMEOUT = 90.0  # generous: the machine is shared; a healthy run takes seconds
TINY = ["--maze", "brio-easy", "--demos", "1", "--checkpoint-games", "2", "--no-progress"]


def _practice(db: Path, *argv: str) -> list[str]:
    return ["practice", *argv, "--sessions-db", str(db)]


def _row(db: Path, sid: int) -> SessionRow:
    with SessionStore(db) as store:
        return store.get(sid)


def _spawn(db: Path, *argv: str) -> subprocess.Popen:
    """`labyrinth practice ...` in its own process (its own terminal-less stdin: Ctrl-C comes as SIGINT)."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.Popen(
        [sys.executable, "-m", "labyrinth_core.cli", *_practice(db, *argv)],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _until_games(db: Path, sid: int, n: int, child: subprocess.Popen) -> None:
    deadline = time.monotonic() + TIMEOUT
    while not db.exists() or _games_done(db, sid) < n:
        assert child.poll() is None, child.communicate()
        assert time.monotonic() < deadline, f"session {sid} never reached {n} games"
        time.sleep(0.05)


def _stderr_line(child: subprocess.Popen) -> str:
    """The child's next line on stderr (within TIMEOUT)."""
    ready, _, _ = select.select([child.stderr], [], [], TIMEOUT)
    assert ready, "no line on stderr"
    return child.stderr.readline()


def _games_done(db: Path, sid: int) -> int:
    with SessionStore(db) as store:
        rows = [r for r in store.list() if r.id == sid]
    return rows[0].games_done if rows else -1


def test_start_list_show_export_end_to_end(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    db = tmp_path / "runs" / "sessions.sqlite"  # its folders are made
    assert main(_practice(db, "start", *TINY, "--practice-games", "3")) == 0
    out = capsys.readouterr().out
    assert out.startswith("session 1: primitives (tables) on brio-easy, 3 games, seed 0, demonstrations ")
    assert out.endswith("session 1 done: 3 of 3 games\n")

    assert main(_practice(db, "list")) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split() == ["id", "state", "maze", "learner", "q", "games", "last10", "created"]
    assert lines[1].split()[:6] == ["1", "done", "brio-easy", "primitives", "tables", "3/3"]

    assert main(_practice(db, "show", "1", "--json")) == 0
    shown = json.loads(capsys.readouterr().out)
    assert {"id", "state", "config", "games"} <= set(shown) and shown["id"] == 1 and shown["state"] == "done"
    assert shown["config"]["maze"] == "brio-easy" and shown["config"]["games"] == 3
    assert [g["game"] for g in shown["games"]] == [0, 1, 2]
    for game in shown["games"]:
        assert {"game", "time", "hole_falls", "resets", "completed", "primitives"} <= set(game)
        assert game["time"] > 0 and game["primitives"] > 0

    assert main(_practice(db, "list", "--json")) == 0
    (listed,) = json.loads(capsys.readouterr().out)
    times = [g["time"] for g in shown["games"]]
    assert listed["games_done"] == 3 and listed["recent_mean"] == pytest.approx(sum(times) / 3)
    assert {"id", "state", "maze", "learner", "q", "games_done", "games", "recent_mean", "created"} <= set(listed)

    assert main(_practice(db, "show", "1")) == 0
    text = capsys.readouterr().out
    assert "state: done" in text and "mean " in text and len(text.splitlines()) == 3 + 1 + 3 + 1

    out_csv = tmp_path / "games.csv"
    assert main(_practice(db, "export", "1", "--csv", str(out_csv))) == 0
    assert capsys.readouterr().out == f"wrote {out_csv}: 3 games of session 1\n"
    with out_csv.open() as f:
        rows = list(csv.DictReader(f))
    assert [float(r["time"]) for r in rows] == pytest.approx(times) and rows[0]["hole_falls"].isdigit()
    assert "--csv" in one_line_error(capsys, *_practice(db, "export", "1", "--csv", str(tmp_path)))


def test_detach_queues_stop_ends_and_what_cannot_be_done_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    db = tmp_path / "s.sqlite"
    ids = "teacher-0-000,teacher-0-001"
    assert main(_practice(db, "start", *TINY[:2], "--demo-ids", ids, "--practice-games", "2", "--detach")) == 0
    out = capsys.readouterr().out
    assert "demonstrations teacher-0-000, teacher-0-001" in out and "queued:" in out
    assert _row(db, 1).state == "queued" and _row(db, 1).demo_ids == ids.split(",")
    assert main(_practice(db, "stop", "1")) == 0
    assert capsys.readouterr().out == "session 1 stopped after 0 of 2 games\n"
    assert _row(db, 1).state == "done" and _row(db, 1).reason == "stopped"
    assert "session 1 is done" in one_line_error(capsys, *_practice(db, "resume", "1"))
    assert "session 1 is done" in one_line_error(capsys, *_practice(db, "stop", "1"))
    assert f"no session 7 in {db}" in one_line_error(capsys, *_practice(db, "show", "7"))

    with SessionStore(db) as store:  # one running in another live process (this one) is refused
        sid = store.create(_row(db, 1).config, ["teacher-0-000"], None)
        assert store.claim(sid, f"{os.uname().nodename}:{os.getpid()}")
    assert f"session {sid} is running" in one_line_error(capsys, *_practice(db, "resume", str(sid)))
    assert main(_practice(db, "stop", str(sid))) == 0  # asked: its runner stops after its game
    assert "stops after the game in progress" in capsys.readouterr().out
    assert _row(db, sid).request == "stop"


def test_a_maze_file_and_demonstrations_folder_are_kept_as_absolute_paths(
    tmp_path: Path, capsys: pytest.CaptureFixture, monkeypatch: pytest.MonkeyPatch
) -> None:
    # a server started in another folder must find them when it runs or resumes the session
    (tmp_path / "my-maze.json").write_text((ROOT / "labyrinth_core/sim/mazes/brio-easy.json").read_text())
    (tmp_path / "demos").symlink_to(ROOT / "demos")
    monkeypatch.chdir(tmp_path)
    assert (
        main(
            [
                "practice",
                "start",
                "--maze",
                "my-maze.json",
                "--demos-dir",
                "demos",
                "--demos",
                "1",
                "--practice-games",
                "1",
                "--detach",
                "--sessions-db",
                "s.sqlite",
            ]
        )
        == 0
    )
    capsys.readouterr()
    config = _row(tmp_path / "s.sqlite", 1).config
    assert config.maze == str(tmp_path / "my-maze.json") and config.demos_dir == str((tmp_path / "demos").resolve())


def test_a_session_that_fails_in_the_foreground_is_one_line_saying_how_to_resume(
    tmp_path: Path, capsys: pytest.CaptureFixture, monkeypatch: pytest.MonkeyPatch
) -> None:
    from labyrinth_core.sessions import runner

    def broken(config, demo_ids):
        raise RuntimeError("the learner broke\non two lines")

    db = tmp_path / "s.sqlite"
    monkeypatch.setattr(runner, "make_learner", broken)
    assert main(_practice(db, "start", *TINY, "--practice-games", "2")) == 2
    out, err = capsys.readouterr()
    assert out.startswith("session 1: primitives") and out.count("\n") == 1  # what it was, then the error
    assert err == (
        "labyrinth: error: session 1 failed (RuntimeError: the learner broke on two lines); its finished "
        f"games are kept: labyrinth practice resume 1 --sessions-db {db}\n"
    )
    row = _row(db, 1)
    assert row.state == "failed" and row.reason == "RuntimeError: the learner broke on two lines"


@pytest.mark.parametrize(
    "argv,message",
    [
        (["--demos", "0"], "--demos must be at least 1"),
        (["--demo-ids", "a,,b"], "--demo-ids takes demonstration ids a,b,c"),
        (["--demo-ids", "no-such-game"], "no completed demonstration 'no-such-game'"),
        (["--demos", "1", "--demo-ids", "teacher-0-000"], "give --demos (a number picked at random) or --demo-ids"),
        (["--demos", "1..2"], "--demos takes one number here, got 1,2"),
        (["--demos", "60"], "asked for 60 demonstrations"),
        (["--learner", "direct", "--q", "lwpr"], "q must be tables"),
        (["--maze", "no-such-maze"], "no maze 'no-such-maze': not a built-in"),
        (["--practice-games", "0"], "--practice-games must be at least 1, got 0"),
    ],
)
def test_each_mistake_is_one_line_and_queues_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture, argv: list[str], message: str
) -> None:
    db = tmp_path / "s.sqlite"
    base = ["--maze", "brio-easy", "--practice-games", "2"]
    assert message in one_line_error(capsys, *_practice(db, "start", *base, *argv))
    if db.exists():
        with SessionStore(db) as store:
            assert store.list() == []


def test_an_unusable_database_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    corrupt = tmp_path / "corrupt.sqlite"
    corrupt.write_bytes(b"this is not a database" * 100)
    newer = tmp_path / "newer.sqlite"
    with sqlite3.connect(newer) as db:
        db.execute("PRAGMA user_version = 3")
    for command in (["list"], ["show", "1"], ["resume", "1"], ["start", *TINY, "--practice-games", "1"]):
        assert str(corrupt) in one_line_error(capsys, *_practice(corrupt, *command))
        assert "newer labyrinth (schema 3 > 1)" in one_line_error(capsys, *_practice(newer, *command))
    assert corrupt.read_bytes() == b"this is not a database" * 100  # nothing lost
    assert "is a folder" in one_line_error(capsys, *_practice(tmp_path, "list"))


def test_list_names_an_unreadable_session_and_lists_the_rest(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    db = tmp_path / "s.sqlite"
    for _ in range(2):
        assert main(_practice(db, "start", *TINY, "--practice-games", "1", "--detach")) == 0
    with sqlite3.connect(db) as raw:  # as a newer program, or a damaged file, might leave it
        raw.execute("""UPDATE sessions SET config = '{"maze": "brio-easy", "games": -4}' WHERE id = 1""")
    capsys.readouterr()
    assert main(_practice(db, "list", "--json")) == 0
    out, err = capsys.readouterr()
    assert [r["id"] for r in json.loads(out)] == [2]
    assert err.startswith("labyrinth: session 1 is unreadable: its config does not load (games")
    assert err.count("\n") == 1
    assert "session 1 in" in one_line_error(capsys, *_practice(db, "show", "1"))


@pytest.mark.parametrize(
    "damage",
    ["time = 'NaN'", "time = 9e999", "hole_falls = -1"],
    ids=["NaN text", "infinite time", "negative falls"],
)
def test_a_damaged_game_row_is_named_and_every_session_still_listed(
    tmp_path: Path, capsys: pytest.CaptureFixture, damage: str
) -> None:
    db = tmp_path / "s.sqlite"
    for _ in range(2):
        assert main(_practice(db, "start", *TINY, "--games", "1")) == 0
    with sqlite3.connect(db) as raw:
        raw.execute(f"UPDATE games SET {damage} WHERE session = 1")
    capsys.readouterr()
    assert main(_practice(db, "list", "--json")) == 0
    out, err = capsys.readouterr()
    listed = json.loads(out)
    assert [r["id"] for r in listed] == [1, 2] and listed[0]["recent_mean"] is None
    assert listed[1]["recent_mean"] is not None
    assert err.startswith("labyrinth: session 1 in ") and "is unreadable: game 0: " in err and err.count("\n") == 1
    assert main(_practice(db, "list")) == 0  # the table too
    assert capsys.readouterr().out.count("done") == 2


def test_every_subcommand_explains_itself_and_its_database(capsys: pytest.CaptureFixture) -> None:
    for command in ("start", "list", "show", "resume", "stop", "export"):
        with pytest.raises(SystemExit) as exit_:
            main(["practice", command, "--help"])
        assert exit_.value.code == 0
        text = " ".join(capsys.readouterr().out.split())
        assert "--sessions-db FILE the sessions database (default: runs/sessions.sqlite)" in text, command
    with pytest.raises(SystemExit):
        main(["--help"])
    commands = [line.split()[0] for line in capsys.readouterr().out.splitlines() if line.startswith("    ")]
    assert commands.index("experiment") + 1 == commands.index("practice") < commands.index("serve")


def test_ctrl_c_pauses_after_the_game_and_resume_goes_on_to_the_end(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    db = tmp_path / "s.sqlite"
    games = 14
    child = _spawn(db, "start", *TINY, "--practice-games", str(games))
    _until_games(db, 1, 2, child)
    child.send_signal(signal.SIGINT)
    out, err = child.communicate(timeout=TIMEOUT)
    assert child.returncode == 0, err
    row = _row(db, 1)
    assert row.state == "paused" and row.reason is None and 2 <= row.games_done < games
    assert "pausing after the game in progress" in err
    assert out.splitlines()[-1] == (
        f"session 1 paused after {row.games_done} of {games} games; go on with: "
        f"labyrinth practice resume 1 --sessions-db {db}"
    )
    with SessionStore(db) as store:
        assert store.checkpoint(1).games == row.games_done  # checkpointed at the pause

    assert main(_practice(db, "resume", "1", "--no-progress")) == 0
    assert capsys.readouterr().out.endswith(f"session 1 done: {games} of {games} games\n")
    assert _row(db, 1).games_done == games


def test_a_second_ctrl_c_stops_mid_game_and_resume_replays_from_the_checkpoint(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    db = tmp_path / "s.sqlite"
    # the direct learner's uncapped games take a few tenths of a second on brio-easy: both Ctrl-Cs, sent
    # as soon as the first game's checkpoint is in, land inside the second game (seed 3: the longest
    # second game of seeds 0-8, 447 s of game time, ≈ 27,000 steps)
    child = _spawn(
        db, "start", *TINY, "--learner", "direct", "--practice-games", "2", "--checkpoint-games", "1", "--seed", "3"
    )
    _until_games(db, 1, 1, child)
    deadline = time.monotonic() + TIMEOUT
    while True:  # past the first game's checkpoint, into the second game
        with SessionStore(db) as store:
            saved = store.checkpoint(1)
        if saved is not None and saved.games == 1:
            break
        assert child.poll() is None and time.monotonic() < deadline, "no checkpoint after the first game"
        time.sleep(0.005)
    child.send_signal(signal.SIGINT)
    first = _stderr_line(child)  # the first Ctrl-C was handled: the second one comes inside the same game
    assert first.startswith("pausing after the game in progress"), first
    child.send_signal(signal.SIGINT)
    _paused_after_one_game_then_resumed(child, db, capsys, "interrupted (Ctrl-C)")


def _paused_after_one_game_then_resumed(
    child: subprocess.Popen, db: Path, capsys: pytest.CaptureFixture, reason: str
) -> None:
    """The stopped session is paused after its first game with `reason`, said without a traceback, and
    `resume` plays it to the end."""
    out, err = child.communicate(timeout=TIMEOUT)
    assert child.returncode == 0, err
    row = _row(db, 1)
    assert row.state == "paused" and row.reason == reason and row.games_done == 1
    assert "Traceback" not in err and f"paused after 1 of 2 games ({reason})" in out

    assert main(_practice(db, "resume", "1", "--no-progress")) == 0
    assert capsys.readouterr().out.endswith("session 1 done: 2 of 2 games\n")


def test_sigterm_pauses_a_foreground_session_and_says_so(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    db = tmp_path / "s.sqlite"
    # as the second Ctrl-C above: seed 3's long second game is where the signal lands
    child = _spawn(
        db, "start", *TINY, "--learner", "direct", "--practice-games", "2", "--checkpoint-games", "1", "--seed", "3"
    )
    _until_games(db, 1, 1, child)
    child.send_signal(signal.SIGTERM)
    _paused_after_one_game_then_resumed(child, db, capsys, "terminated (SIGTERM)")


def test_a_killed_foreground_session_is_failed_by_list_and_resumed(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    db = tmp_path / "s.sqlite"
    games = 14
    child = _spawn(db, "start", *TINY, "--practice-games", str(games))
    _until_games(db, 1, 3, child)
    child.send_signal(signal.SIGKILL)
    child.communicate(timeout=TIMEOUT)
    assert _row(db, 1).state == "running"  # nobody said otherwise
    assert main(_practice(db, "list", "--json")) == 0
    (listed,) = json.loads(capsys.readouterr().out)
    assert listed["state"] == "failed" and listed["reason"] == f"interrupted: process {child.pid} is gone"
    kept = listed["games_done"]
    assert 3 <= kept < games

    assert main(_practice(db, "resume", "1", "--no-progress")) == 0
    assert capsys.readouterr().out.endswith(f"session 1 done: {games} of {games} games\n")
    with SessionStore(db) as store:
        assert [g.game for g in store.games(1)] == list(range(games))


def test_start_resume_stop_export_print_json(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    db = tmp_path / "s.sqlite"
    keys = {"id", "state", "reason", "maze", "learner", "games_done", "games", "capped_games", "demo_ids"}
    assert main(_practice(db, "start", *TINY, "--practice-games", "1", "--detach", "--json")) == 0
    out, err = capsys.readouterr()
    queued = json.loads(out)  # stdout is the JSON alone; what the session is went to stderr
    assert keys <= set(queued) and (queued["id"], queued["state"], queued["games_done"]) == (1, "queued", 0)
    assert err.startswith("session 1: primitives (tables) on brio-easy, 1 game")
    assert main(_practice(db, "resume", "1", "--json")) == 0
    done = json.loads(capsys.readouterr().out)
    assert (done["state"], done["games_done"], done["games"]) == ("done", 1, 1) and done["capped_games"] in (0, 1)
    assert done["demo_ids"] == queued["demo_ids"] and len(done["demo_ids"]) == 1
    out_csv = tmp_path / "games.csv"
    assert main(_practice(db, "export", "1", "--csv", str(out_csv), "--json")) == 0
    assert json.loads(capsys.readouterr().out) == {"id": 1, "csv": str(out_csv), "games": 1}
    assert main(_practice(db, "start", *TINY, "--practice-games", "1", "--detach")) == 0
    capsys.readouterr()
    assert main(_practice(db, "stop", "2", "--json")) == 0
    stopped = json.loads(capsys.readouterr().out)
    assert (stopped["id"], stopped["state"], stopped["reason"], stopped["stopping"]) == (2, "done", "stopped", False)


def test_a_capped_game_is_said(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    db = tmp_path / "s.sqlite"
    assert main(_practice(db, "start", *TINY, "--practice-games", "1", "--max-seconds", "0.5")) == 0
    out = capsys.readouterr().out
    assert "1 game reached the --max-seconds cap of 0.5 s without reaching the goal" in out
    assert main(_practice(db, "show", "1", "--json")) == 0
    assert json.loads(capsys.readouterr().out)["config"]["max_game_seconds"] == 0.5
