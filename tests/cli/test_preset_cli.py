"""`--preset`: the experiments and practice sessions start from the named preset and record it."""

from __future__ import annotations

import json
from pathlib import Path

from labyrinth_core.cli.main import main
from labyrinth_core.learning.presets import preset
from labyrinth_core.sessions.store import SessionStore


def test_experiment_observe_runs_the_paper_preset_and_records_every_field(tmp_path: Path, capsys) -> None:
    argv = ["experiment", "observe", "--maze", "brio-easy", "--demos", "1", "--trials", "1", "--test-games", "1"]
    assert main([*argv, "--out", str(tmp_path / "paper"), "--preset", "paper", "--json", "--no-progress"]) == 0
    config = json.loads(capsys.readouterr().out)["config"]
    assert config["preset"] == "paper"
    assert config["learner"] == preset("paper").learner.model_dump(mode="json")


def test_practice_start_records_the_preset_and_its_settings(tmp_path: Path) -> None:
    db = tmp_path / "sessions.sqlite"
    for name in ("paper", "default"):
        argv = ["practice", "start", "--maze", "brio-easy", "--demos", "1", "--detach", "--sessions-db", str(db)]
        assert main([*argv, "--preset", name]) == 0
    with SessionStore(db) as store:
        paper, default = store.get(1).config, store.get(2).config
    assert paper.preset == "paper" and default.preset == "default"
    assert paper.observation == preset("paper").learner  # failure_scale is None in the paper preset already
    assert paper.practice == preset("paper").practice
    assert default.observation == preset("default").learner.model_copy(update={"failure_scale": None})
    assert default.practice == preset("default").practice
