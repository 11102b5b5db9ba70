"""`experiment observe`'s options: each mistake is one line naming the flag, before any work."""

from __future__ import annotations

from pathlib import Path

import pytest

from labyrinth_core.cli.experiment import demo_counts
from labyrinth_core.cli.main import main
from labyrinth_core.errors import LabyrinthError


def test_observe_options_are_checked(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    assert demo_counts("5") == [5] and demo_counts("1..5") == [1, 2, 3, 4, 5] and demo_counts("1,3") == [1, 3]
    for bad in ("0", "3..1", "a", "1..x"):
        with pytest.raises(LabyrinthError):
            demo_counts(bad)
    out = str(tmp_path / "o")
    for extra in (["--learner", '{"metric": {"velocity": -1}}'], ["--learner", "[1"], ["--neighbours", "9"],
                  ["--trials", "0"], ["--demos", "60"]):
        assert main(["experiment", "observe", "--out", out, "--no-progress", *extra]) == 2
        err = capsys.readouterr().err
        assert err.startswith("labyrinth: error:") and err.count("\n") == 1
    with pytest.raises(LabyrinthError, match="write the smaller number first"):
        demo_counts("5..1")
    a_file = tmp_path / "a-file"
    a_file.write_text("x")
    for where, text in ((a_file, "exists and is not a folder"), (a_file / "sub", "cannot create --out")):
        assert main(["experiment", "observe", "--out", str(where), "--no-progress", "--demos", "1", "--trials", "1",
                     "--games", "1"]) == 2
        err = capsys.readouterr().err
        assert err.startswith("labyrinth: error:") and err.count("\n") == 1 and text in err, err
    for argv in (["experiment", "observe", "--out", out, "--no-progress", "--seed", "-1"],
                 ["bench", "agent", "--seed", "-1"]):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.startswith("labyrinth: error:") and err.count("\n") == 1 and "--seed must be 0 or more" in err, err
