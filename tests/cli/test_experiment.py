"""`experiment observe`: each mistake is one line naming the flag, before any work; resuming is safe."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from labyrinth_core.cli.main import main
from labyrinth_core.cli.options import demo_counts
from labyrinth_core.demos.store import default_demos_dir
from labyrinth_core.errors import LabyrinthError


def test_observe_options_are_checked(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    assert demo_counts("5") == [5] and demo_counts("1..5") == [1, 2, 3, 4, 5] and demo_counts("1,3") == [1, 3]
    for bad in ("0", "3..1", "a", "1..x"):
        with pytest.raises(LabyrinthError):
            demo_counts(bad)
    out = str(tmp_path / "o")
    for extra in (
        ["--learner-settings", '{"metric": {"velocity": -1}}'],
        ["--learner-settings", "[1"],
        ["--neighbours", "9"],
        ["--trials", "0"],
        ["--demos", "60"],
    ):
        assert main(["experiment", "observe", "--out", out, "--no-progress", *extra]) == 2
        err = capsys.readouterr().err
        assert err.startswith("labyrinth: error:") and err.count("\n") == 1
    with pytest.raises(LabyrinthError, match="write the smaller number first"):
        demo_counts("5..1")
    a_file = tmp_path / "a-file"
    a_file.write_text("x")
    for where, text in ((a_file, "exists and is not a folder"), (a_file / "sub", "cannot create --out")):
        assert (
            main(
                [
                    "experiment",
                    "observe",
                    "--out",
                    str(where),
                    "--no-progress",
                    "--demos",
                    "1",
                    "--trials",
                    "1",
                    "--test-games",
                    "1",
                ]
            )
            == 2
        )
        err = capsys.readouterr().err
        assert err.startswith("labyrinth: error:") and err.count("\n") == 1 and text in err, err
    for argv in (
        ["experiment", "observe", "--out", out, "--no-progress", "--seed", "-1"],
        ["bench", "agent", "--seed", "-1"],
    ):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.startswith("labyrinth: error:") and err.count("\n") == 1 and "--seed must be 0 or more" in err, err
    assert main(["bench", "agent", "--warm-games", "-1"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("labyrinth: error:") and err.count("\n") == 1 and "--warm-games must be 0 or more" in err, err


def _observe(capsys: pytest.CaptureFixture, db: Path, out: Path, *extra: str) -> tuple[int, str]:
    code = main(
        [
            "experiment",
            "observe",
            "--demos",
            "1",
            "--trials",
            "2",
            "--test-games",
            "1",
            "--max-seconds",
            "3",
            "--jobs",
            "1",
            "--no-progress",
            "--demos-dir",
            str(db),
            "--out",
            str(out),
            *extra,
        ]
    )
    return code, capsys.readouterr().err


def test_observe_resumes_only_on_the_same_demonstrations(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    db, out = tmp_path / "demos", tmp_path / "results"
    (db / "brio-medium").mkdir(parents=True)
    for gid in ("teacher-0-000", "teacher-0-001"):
        shutil.copy(default_demos_dir() / "brio-medium" / f"{gid}.npz", db / "brio-medium")
    assert _observe(capsys, db, out) == (0, "")
    first = (out / "results.csv").read_bytes()
    (out / "trials" / "k1-t1.json").write_text("{}")  # a damaged trial file is run again, to the same record
    assert _observe(capsys, db, out) == (0, "") and (out / "results.csv").read_bytes() == first
    (out / "figure" / "agent-k1-t0-g0.npz").write_bytes(b"junk")  # so is the Figure-4 trial, its game damaged
    assert _observe(capsys, db, out) == (0, "") and (out / "results.csv").read_bytes() == first
    shutil.copy(db / "brio-medium" / "teacher-0-000.npz", db / "brio-medium" / "copy-0.npz")
    code, err = _observe(capsys, db, out)
    assert code == 2 and err.count("\n") == 1 and err.startswith(f"labyrinth: error: {out} holds trials made on"), err
    assert "1 added (brio-medium/copy-0)" in err and err.rstrip().endswith(
        "use another --out, or --restart to discard its trials"
    )
    assert _observe(capsys, db, out, "--fresh") == (0, "labyrinth: warning: --fresh is deprecated, use --restart\n")
    assert _observe(capsys, db, out, "--restart") == (0, "")
    assert json.loads((out / "summary.json").read_text())["database_games"] == 3


def test_observe_names_demos_when_the_database_is_too_small(capsys: pytest.CaptureFixture, tmp_path: Path) -> None:
    code = main(["experiment", "observe", "--out", str(tmp_path / "o"), "--no-progress", "--demos", "1,60"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1
    assert err.startswith("labyrinth: error: --demos goes up to 60 but the database has ") and "usable games" in err


def test_observe_refuses_a_cap_that_never_ends_a_game(capsys: pytest.CaptureFixture, tmp_path: Path) -> None:
    for cap in ("inf", "nan", "0"):
        assert main(["experiment", "observe", "--out", str(tmp_path / "o"), "--max-seconds", cap]) == 2
        err = capsys.readouterr().err
        assert (
            err.startswith("labyrinth: error: --max-seconds must be a positive finite number") and err.count("\n") == 1
        )


def test_learner_json_that_nests_too_deeply_is_one_line(capsys: pytest.CaptureFixture, tmp_path: Path) -> None:
    assert main(["experiment", "observe", "--out", str(tmp_path / "o"), "--learner-settings", "[" * 100_000]) == 2
    err = capsys.readouterr().err
    assert err == "labyrinth: error: --learner-settings is not valid JSON: nested too deeply\n"


def test_observe_keeps_failure_avoidance_only_when_asked(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    db = tmp_path / "demos"
    (db / "brio-medium").mkdir(parents=True)
    shutil.copy(default_demos_dir() / "brio-medium" / "teacher-0-000.npz", db / "brio-medium")
    for flag, kept in (([], False), (["--failure-avoidance"], True)):
        out = tmp_path / f"results-{kept}"
        assert _observe(capsys, db, out, "--trials", "1", *flag) == (0, "")
        assert json.loads((out / "summary.json").read_text())["config"]["failure_avoidance"] is kept
    with pytest.raises(SystemExit):
        main(["experiment", "observe", "--help"])
    text = " ".join(capsys.readouterr().out.split())  # whatever the terminal's width
    assert "--failure-avoidance" in text and "(default: 3,600 s" in text and "180 s" not in text


def test_compare_takes_the_direct_learners_settings_as_json(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "c"
    for bad, text in (
        ('{"max_speed": -1}', "--direct: max_speed:"),
        ("[1]", "--direct must be a JSON object"),
        ('{"holes": 1}', "--direct: holes: Extra inputs"),
        ("{", "--direct is not valid JSON"),
    ):
        assert main(["experiment", "compare", "--learners", "direct", "--out", str(out), "--direct", bad]) == 2
        err = capsys.readouterr().err
        assert err.startswith("labyrinth: error:") and err.count("\n") == 1 and text in err, err
    assert (
        main(
            [
                "experiment",
                "compare",
                "--learners",
                "direct",
                "--trials",
                "1",
                "--practice-games",
                "1",
                "--max-seconds",
                "2",
                "--no-progress",
                "--jobs",
                "1",
                "--out",
                str(out),
                "--direct",
                '{"hole_ends_lookahead": false}',
            ]
        )
        == 0
    )
    config = json.loads((out / "config.json").read_text())
    assert config["config"]["direct"]["hole_ends_lookahead"] is False


def test_observe_table_gives_the_std_over_trial_means_and_says_so() -> None:
    from labyrinth_core.experiments.observe import format_summary

    row = {"mean_time": 40.0, "std_time": 9.5, "std_trial_means": 2.25, "mean_falls": 0.5, "mean_resets": 0.1}
    summary = {
        "maze": "brio-easy",
        "by_demos": {"1": {**row, "capped_games": 0, "games": 20}},
        "database_games": 50,
        "teacher_mean_time": 23.0,
        "teacher_std_time": 1.25,
    }
    lines = format_summary(summary).splitlines()
    assert lines[0].endswith("(mean ± std over trial means)")
    assert lines[2].split()[:4] == ["1", "40.0", "±", "2.2"]  # the trials' spread, not the games' 9.5
    assert lines[-1].endswith("23.0 ± 1.2 s (std over its games)")
