"""`labyrinth eval`: a policy's test games, their mean and spread; `session:N` plays a practice session's
player (learning frozen) in eval and play; commands that only read never create a sessions database."""

from __future__ import annotations

import json
import statistics
from contextlib import closing
from pathlib import Path

import pytest

from labyrinth_core.cli.main import main
from labyrinth_core.policies import make_policy
from labyrinth_core.sessions.runner import practised_agent
from labyrinth_core.sessions.store import SessionStore
from labyrinth_core.sim.game import GameRules, run_game
from labyrinth_core.sim.maze import load_maze
from tests.cli.test_core import one_line_error

MAZE = "brio-easy"


def _eval(capsys: pytest.CaptureFixture, *argv: str) -> dict:
    capsys.readouterr()
    assert main(["eval", "--maze", MAZE, "--no-progress", "--json", *argv]) == 0
    return json.loads(capsys.readouterr().out)


def _times(policy, seeds: range, cap: float = 3600.0) -> list[float]:
    rules = GameRules(max_game_seconds=cap)
    return [run_game(load_maze(MAZE), policy, seed=s, rules=rules).result().time for s in seeds]


def test_eval_reports_the_mean_and_spread_of_the_games_it_plays(capsys: pytest.CaptureFixture) -> None:
    spec = f"agent:k=2,maze={MAZE}"
    out = _eval(capsys, "--policy", spec, "--test-games", "3", "--seed", "5")
    times = _times(make_policy(spec), range(5, 8))
    assert out["mean_time"] == pytest.approx(statistics.fmean(times))
    assert out["std_time"] == pytest.approx(statistics.pstdev(times))
    assert (out["min_time"], out["max_time"]) == (min(times), max(times))
    assert [r["seed"] for r in out["results"]] == [5, 6, 7] and out["completed"] + out["capped"] == 3
    capsys.readouterr()
    assert main(["eval", "--maze", MAZE, "--no-progress", "--policy", spec, "--test-games", "2"]) == 0
    assert "± the std over 2 games seeded 0..1" in capsys.readouterr().out


def test_a_practice_sessions_player_is_evaluated_and_played_as_it_was_left(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    db = tmp_path / "s.sqlite"
    start = ["practice", "start", "--sessions-db", str(db), "--maze", MAZE, "--learner", "direct"]
    assert main([*start, "--practice-games", "2", "--max-seconds", "20", "--no-progress"]) == 0
    spec = f"session:1,db={db}"
    out = _eval(capsys, "--policy", spec, "--test-games", "2", "--max-seconds", "20")
    with closing(SessionStore(db)) as store:
        times = _times(practised_agent(store, 1), range(2), cap=20.0)
    assert out["mean_time"] == pytest.approx(statistics.fmean(times))
    capsys.readouterr()
    assert main(["play", "--maze", MAZE, "--policy", spec, "--max-seconds", "20", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["time"] == pytest.approx(times[0])
    message = one_line_error(capsys, "eval", "--policy", spec, "--maze", "brio-medium", "--no-progress")
    assert f"practised on maze '{MAZE}', not 'brio-medium': give --maze {MAZE}" in message
    assert "no session 9" in one_line_error(capsys, "eval", "--policy", f"session:9,db={db}", "--maze", MAZE)
    assert "session:N" in one_line_error(capsys, "eval", "--policy", "session:x", "--maze", MAZE)


def test_reading_commands_never_create_a_sessions_database(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    db = tmp_path / "nothing" / "s.sqlite"
    message = one_line_error(capsys, "eval", "--policy", f"session:1,db={db}", "--maze", MAZE)
    assert f"no sessions database at {db}" in message
    capsys.readouterr()
    assert main(["practice", "list", "--sessions-db", str(db)]) == 0
    assert "no database yet" in capsys.readouterr().out
    assert main(["practice", "list", "--sessions-db", str(db), "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == []
    for command in (["show", "1"], ["stop", "1"], ["resume", "1"], ["export", "1", "--csv", str(tmp_path / "g.csv")]):
        assert f"no sessions database at {db}" in one_line_error(capsys, "practice", *command, "--sessions-db", str(db))
    assert not db.parent.exists()
