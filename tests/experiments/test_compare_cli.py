"""`labyrinth experiment compare` and `labyrinth bench qlearn` on the command line: the mistakes the
issue names are one line and exit 2, in seconds; a tiny run prints its table."""

from __future__ import annotations

import json
import socket
import time
from pathlib import Path

import pytest

from labyrinth_core.cli.main import main


def _compare(out: Path, *extra: str) -> list[str]:
    return ["experiment", "compare", "--out", str(out), "--no-progress", "--trials", "1", "--max-seconds", "5", *extra]


def test_bad_input_is_one_line_and_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    t0 = time.monotonic()
    for extra, words in [
        (["--learners", "direct,sideways"], "unknown learner 'sideways'"),
        (["--learners", "direct", "--executor", "ray", "--ray-address", f"127.0.0.1:{port}"], "does not answer"),
        (["--learners", "direct", "--practice-games", "direct=x"], "--practice-games takes N or NAME=N"),
        (["--learners", "direct", "--trials", "0"], "--trials must be at least 1"),
    ]:
        assert main(_compare(tmp_path / "out", *extra)) == 2, extra
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and words in err, (extra, err)
    assert time.monotonic() - t0 < 20


def test_a_tiny_run_prints_its_table_and_refuses_a_folder_of_other_settings(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    out = tmp_path / "out"
    assert main(_compare(out, "--learners", "direct", "--practice-games", "2", "--jobs", "1")) == 0
    text = capsys.readouterr().out
    assert "direct" in text and "teacher's mean" in text and (out / "fig7.png").exists()
    assert main(_compare(out, "--learners", "direct", "--practice-games", "2", "--jobs", "1", "--json")) == 0
    assert json.loads(capsys.readouterr().out)["learners"]["direct"]["games"] == 2
    assert main(_compare(out, "--learners", "direct", "--practice-games", "3", "--jobs", "1")) == 2
    assert "other settings" in capsys.readouterr().err


def test_bench_qlearn_prints_its_figures(capsys: pytest.CaptureFixture) -> None:
    assert main(["bench", "qlearn", "--lockstep", "3", "--steps", "120", "--json"]) == 0
    f = json.loads(capsys.readouterr().out)
    assert {"learn_steps_per_s", "sim_steps_per_s", "ratio", "table_cells", "bytes_per_cell"} <= set(f)
    assert f["learn_steps"] == 360 and f["table_cells"] > 0 and 0 < f["ratio"] <= 1.5
