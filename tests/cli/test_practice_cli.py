"""`experiment practice` and `experiment weights` on the command line, tiny (k = 1, 1 trial, 2 practice
games, 1 test game, tables): they run end to end on the executor the options name, write their results,
resume, and each mistake is one line naming its flag."""

from __future__ import annotations

import json
from collections.abc import Callable, Iterator, Sequence
from contextlib import AbstractContextManager
from pathlib import Path

import pytest

from labyrinth_core.cli import experiment_practice
from labyrinth_core.cli.main import main
from labyrinth_core.experiments.executors import LocalExecutor
from tests.cli.test_core import one_line_error

TINY = ["--trials", "1", "--practice-games", "2", "--test-games", "1", "--q", "tables", "--jobs", "1", "--no-progress"]


class CountingExecutor(LocalExecutor):
    """The local executor, counting the experiments' calls: proof that the command's executor is the one used."""

    def __init__(self, jobs: int) -> None:
        super().__init__(jobs)
        self.units = 0

    def map_unordered(self, work: Callable, specs: Sequence) -> AbstractContextManager[Iterator]:
        self.units += len(specs)
        return super().map_unordered(work, specs)


@pytest.fixture
def executor(monkeypatch: pytest.MonkeyPatch) -> CountingExecutor:
    made = CountingExecutor(1)
    monkeypatch.setattr(experiment_practice, "executor_of", lambda args: made)
    return made


def _practice(out: Path, *extra: str) -> list[str]:
    return ["experiment", "practice", "--demos", "1", *TINY, "--out", str(out), *extra]


def test_practice_writes_its_results_and_resumes(
    tmp_path: Path, capsys: pytest.CaptureFixture, executor: CountingExecutor
) -> None:
    out = tmp_path / "practice"
    assert main(_practice(out)) == 0
    text, err = capsys.readouterr()
    assert err == "" and "learning from practice on brio-medium" in text
    assert f"wrote {out}/results.csv, summary.json, practice_bars.png, practice_curve.png\n" in text
    assert executor.units == 2  # observe and tables, both on the command's executor
    for name in ("results.csv", "summary.json", "practice_bars.png", "practice_curve.png"):
        assert (out / name).stat().st_size > 0, name
    summary = json.loads((out / "summary.json").read_text())
    row = summary["by_demos"]["1"]
    assert set(row) == {"observe", "tables"} and len(row["tables"]["curve"]) == 2
    assert summary["config"]["practice"]["scale"] == "v2" and summary["config"]["learner"]["failure_scale"] is None
    # again, as JSON: every unit is read back, none played again
    stamps = {p.name: p.stat().st_mtime_ns for p in (out / "trials").glob("*.json")}
    assert main(_practice(out, "--json")) == 0
    assert json.loads(capsys.readouterr().out)["by_demos"] == summary["by_demos"]
    assert executor.units == 2 and {p.name: p.stat().st_mtime_ns for p in (out / "trials").glob("*.json")} == stamps
    line = one_line_error(capsys, *_practice(out, "--reward", "direct"))
    assert line.startswith(f"labyrinth: error: {out} holds an experiment with other settings") and line.endswith(
        "use another --out, or --restart to discard its trials"
    )
    line = one_line_error(capsys, *_practice(out, "--practice", '{"beta": 10000}'))  # other practice settings too
    assert "holds an experiment with other settings" in line
    assert main(_practice(tmp_path / "beta", "--practice", '{"beta": 10000}', "--scale", "v1", "--json")) == 0
    config = json.loads(capsys.readouterr().out)["config"]["practice"]
    assert (config["beta"], config["scale"], config["reward"]["kind"]) == (10000.0, "v1", "paper")


def test_weights_writes_figure_6_and_reads_the_options_as_practice_does(
    tmp_path: Path, capsys: pytest.CaptureFixture, executor: CountingExecutor
) -> None:
    out = tmp_path / "weights"
    argv = [
        "experiment",
        "weights",
        "--demos",
        "1",
        *TINY,
        "--position",
        "100,10",
        "--velocity",
        "10",
        "--tilt",
        "1",
        "--out",
        str(out),
    ]
    assert main([*argv, "--json"]) == 0
    text, err = capsys.readouterr()
    summary = json.loads(text)  # stdout is the JSON alone: the progress lines went to stderr
    assert "weights: position = 10 (p10-v10-t1)" in err
    assert sorted(summary["settings"]) == ["p10-v10-t1", "p100-v10-t1"] and executor.units == 4
    assert (out / "weights.png").stat().st_size > 0 and (out / "p10-v10-t1" / "results.csv").exists()
    # the default weights' setting is the practice experiment of the same options, game for game
    assert main(_practice(tmp_path / "practice")) == 0
    capsys.readouterr()
    practice = json.loads((tmp_path / "practice" / "summary.json").read_text())
    assert summary["by_weight"]["position"]["100"] == practice["by_demos"]["1"]
    assert main(argv) == 0  # resumed: the table, and where each setting is
    text = capsys.readouterr().out
    assert "position     10  observe" in text and "each setting's results in p100-v10-t1, p10-v10-t1" in text


@pytest.mark.parametrize(
    "command, extra, words",
    [
        ("practice", ["--q", "forest"], "--q takes tables, lwpr or both (got 'forest')"),
        ("weights", ["--scale", "v3"], "--scale takes v1 or v2 (got 'v3')"),
        ("practice", ["--reward", "fast"], "--reward takes paper or direct (got 'fast')"),
        (
            "weights",
            ["--velocity", "1,-5"],
            "--velocity: a distance weight must be a finite number, 0 or more (got -5)",
        ),
        ("weights", ["--tilt", "1,x"], "--tilt takes comma-separated weights"),
        ("weights", ["--position", "nan"], "--position: a distance weight must be a finite number"),
        ("practice", ["--demos", "0"], "--demos must be at least 1"),
        ("weights", ["--demos", "0"], "--demos must be at least 1"),
        ("weights", ["--demos", "1..3"], "--demos takes one number here, got 1,2,3"),
        ("practice", ["--demos", "1,60"], "--demos goes up to 60 but the database has "),
        ("weights", ["--demos", "60"], "--demos goes up to 60 but the database has "),
        ("practice", ["--practice-games", "0"], "--practice-games must be at least 1, got 0"),
        ("weights", ["--test-games", "0"], "--test-games must be at least 1, got 0"),
        ("practice", ["--max-seconds", "inf"], "--max-seconds must be a positive finite number"),
        ("weights", ["--learner-settings", '{"metric": {"tilt": -1}}'], "--learner-settings: metric.tilt:"),
        ("practice", ["--ray-address", "127.0.0.1:1"], "--ray-address needs --executor ray"),
        ("practice", ["--practice", '{"scale": "v1"}'], "--practice: set scale with --scale, not in --practice"),
        ("weights", ["--practice", '{"reward": {"kind": "direct"}}'], "set reward with --reward"),
        (
            "practice",
            ["--practice", '{"edges": {"velocity": [1, 0, 2, 3]}}'],
            "--practice: edges: cell edges for velocity must increase strictly",
        ),
        ("weights", ["--practice", '{"beta": -1}'], "--practice: beta: Input should be greater than 0"),
        ("practice", ["--practice", "[1]"], "--practice must be a JSON object"),
    ],
)
def test_each_mistake_is_one_line_naming_its_flag(
    tmp_path: Path, capsys: pytest.CaptureFixture, command: str, extra: list[str], words: str
) -> None:
    line = one_line_error(capsys, "experiment", command, "--out", str(tmp_path / "out"), "--no-progress", *extra)
    assert words in line, line
    assert not (tmp_path / "out" / "trials").exists()  # refused before any work


def test_both_commands_explain_themselves(capsys: pytest.CaptureFixture) -> None:
    for command, flags in (
        ("practice", ["--practice-games", "--q tables|lwpr|both", "--figure-demos", "--restart"]),
        ("weights", ["--position W,W,...", "--velocity", "--tilt", "(default: 1,10,100,1000)"]),
    ):
        with pytest.raises(SystemExit) as exit_:
            main(["experiment", command, "--help"])
        text = " ".join(capsys.readouterr().out.split())  # whatever the terminal's width
        assert exit_.value.code == 0 and all(flag in text for flag in flags), text
        assert "--scale v1|v2" in text and "--reward paper|direct" in text and "3,600 s" in text
