"""`experiment ablation`, tiny (brio-easy, 1 trial, 1 test game, 2 practice games, one departure): it runs,
writes its files, resumes without playing a finished variant again, and its table is the variants' summaries."""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Callable, Iterator, Sequence
from contextlib import AbstractContextManager
from pathlib import Path

import pytest

from labyrinth_core.cli import experiment_ablation, experiment_practice
from labyrinth_core.cli.experiment_options import learner_config
from labyrinth_core.cli.main import build_parser, main
from labyrinth_core.experiments import ablation
from labyrinth_core.experiments.ablation import AblationConfig, standard_error
from labyrinth_core.experiments.executors import LocalExecutor
from labyrinth_core.experiments.practice import PracticeConfig
from labyrinth_core.learning.presets import preset
from tests.cli.test_core import one_line_error

TINY = ["--maze", "brio-easy", "--trials", "1", "--test-games", "1", "--practice-games", "2", "--jobs", "1"]


class CountingExecutor(LocalExecutor):
    def __init__(self, jobs: int) -> None:
        super().__init__(jobs)
        self.units = 0

    def map_unordered(self, work: Callable, specs: Sequence) -> AbstractContextManager[Iterator]:
        self.units += len(specs)
        return super().map_unordered(work, specs)


@pytest.fixture
def executor(monkeypatch: pytest.MonkeyPatch) -> CountingExecutor:
    made = CountingExecutor(1)
    monkeypatch.setattr(experiment_ablation, "executor_of", lambda args: made)
    return made


def test_the_cli_names_every_departure_of_the_library() -> None:
    assert experiment_ablation.DEPARTURE_NAMES == ablation.DEPARTURE_NAMES


def test_a_variant_flips_one_switch_of_its_preset_as_run() -> None:
    variants = {v.folder: v for v in AblationConfig(departures=["candidates", "failure_scale"]).variants()}
    assert list(variants) == [
        "default",
        "paper",
        "default--failure_scale",
        "paper--failure_scale",
        "default--candidates",
        "paper--candidates",
    ]  # in the order of DEPARTURES
    default, paper = variants["default"].practice, variants["paper"].practice
    assert default.learner == preset("default").learner.model_copy(update={"failure_scale": None})
    assert variants["default--candidates"].practice == default.model_copy(
        update={"practice": default.practice.model_copy(update={"candidates": None})}
    )
    assert variants["paper--candidates"].practice.practice.candidates == 8
    assert variants["paper--candidates"].practice.learner == paper.learner
    # failure memory is off in every experiment: both variants turn it on, at the default preset's value
    assert variants["default--failure_scale"].value == variants["paper--failure_scale"].value == 10.0
    assert variants["paper--failure_scale"].practice.learner.failure_scale == 10.0


@pytest.mark.parametrize("name", ["default", "paper"])
def test_a_preset_variant_is_the_practice_experiment_of_that_preset(name: str) -> None:
    """Same fingerprint as `experiment practice --preset NAME --demos 5 --q tables`: such a folder resumes as it."""
    args = build_parser().parse_args(
        ["experiment", "practice", "--demos", "5", "--q", "tables", "--out", "o", "--preset", name]
    )
    practised = experiment_practice._practice_settings(args, args.q)
    command = PracticeConfig(
        q=practised.q,
        practice=practised.practice,
        demos=args.demos,
        preset=name,
        learner=learner_config(None, experiment_practice._preset_learner(args)),
    )
    variant = next(v for v in AblationConfig().variants() if v.folder == name)
    assert variant.practice.fingerprint() == command.fingerprint()


def test_ablation_writes_its_table_from_the_variants_and_resumes(
    tmp_path: Path, capsys: pytest.CaptureFixture, executor: CountingExecutor
) -> None:
    out = tmp_path / "ablation"
    argv = ["experiment", "ablation", *TINY, "--departures", "candidates", "--out", str(out), "--no-progress"]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "ablation on brio-easy" in text and "paper, candidates = 8" in text
    assert executor.units == 8  # 4 variants, each observe and tables
    for name in ("ablation.csv", "ablation.md", "summary.json"):
        assert (out / name).stat().st_size > 0, name
    summary = json.loads((out / "summary.json").read_text())
    folders = [r["folder"] for r in summary["rows"]]
    assert folders == ["default", "paper", "default--candidates", "paper--candidates"]
    rows = list(csv.DictReader((out / "ablation.csv").open()))
    markdown = (out / "ablation.md").read_text()
    teacher = summary["teacher_mean_time"]
    for row, line in zip(rows, summary["rows"], strict=True):
        own = json.loads((out / row["folder"] / "summary.json").read_text())["by_demos"]["5"]
        base = json.loads((out / line["preset"] / "summary.json").read_text())["by_demos"]["5"]
        for label, part in (("observe", "observe"), ("practice", "tables")):
            assert float(row[f"{label}_mean"]) == pytest.approx(own[part]["mean_time"], abs=5e-4)
            assert float(row[f"{label}_x_teacher"]) == pytest.approx(own[part]["mean_time"] / teacher, abs=5e-4)
            diff = own[part]["mean_time"] - base[part]["mean_time"]
            assert float(row[f"{label}_diff"]) == pytest.approx(diff, abs=5e-4)
            assert row[f"{label}_se"] == ""  # one trial: no standard error
            assert (
                f"{own[part]['mean_time']:.1f} | {own[part]['mean_time'] / teacher:.2f} | {round(diff, 1) or 0.0:+.1f}"
                in markdown
            )
    # again, as JSON: every variant read back, no unit played again
    stamps = {p: p.stat().st_mtime_ns for p in out.glob("*/trials/*.json")}
    assert len(stamps) == 8
    assert main([*argv, "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["rows"] == summary["rows"]
    assert executor.units == 8 and {p: p.stat().st_mtime_ns for p in out.glob("*/trials/*.json")} == stamps
    line = one_line_error(capsys, *argv, "--reward", "direct")
    assert line.startswith(f"labyrinth: error: {out / 'default'} holds an experiment with other settings")


def test_the_standard_error_is_over_the_trials_means() -> None:
    means = [10.0, 14.0, 12.0]
    population = float(sum((m - 12.0) ** 2 for m in means) / 3) ** 0.5
    se = standard_error({"trials": 3, "std_time": population})
    assert se == pytest.approx(2.0 / math.sqrt(3))  # the sample standard deviation (2.0) over sqrt(3)
    assert standard_error({"trials": 1, "std_time": 0.0}) is None


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--departures", "kernel"], "labyrinth: error: --departures: unknown departure 'kernel': choose from"),
        (["--departures", "candidates,candidates"], "labyrinth: error: --departures names one twice"),
        (["--demos", "1..2"], "labyrinth: error: --demos takes one number here, got 1,2"),
        (["--q", "both"], "labyrinth: error: --q takes tables or lwpr (got 'both')"),
    ],
)
def test_a_mistake_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture, extra: list[str], message: str) -> None:
    line = one_line_error(capsys, "experiment", "ablation", "--out", str(tmp_path / "o"), *extra)
    assert line.startswith(message), line
