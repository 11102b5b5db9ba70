"""The practice and weights experiments, tiny: the summary's keys, resuming, the pictures, bad input."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest
from pydantic import ValidationError

from labyrinth_core.experiments.errors import ExperimentError
from labyrinth_core.experiments.practice import PracticeConfig, figure_game, run_practice
from labyrinth_core.experiments.weights import WeightsConfig, format_weights_summary, run_weights
from labyrinth_core.learning.build import LearningError
from labyrinth_core.viz.practice_figures import draw_practice_figures, draw_weights_figure

TINY = {
    "maze": "brio-medium",
    "demos": [1],
    "trials": 1,
    "practice_games": 3,
    "test_games": 2,
    "figure_demos": 1,
    "figure_after": 1,
    "figure_games": 2,
}


def test_practice_experiment_writes_figure_5_and_the_curve_and_resumes(tmp_path: Path) -> None:
    cfg = PracticeConfig.from_options(q="tables", **TINY)
    logs: list[str] = []
    summary = run_practice(cfg, tmp_path, jobs=1, progress=False, log=logs.append, draw=draw_practice_figures)
    row = summary["by_demos"]["1"]
    assert set(row) == {"observe", "tables"}
    for part in row.values():
        assert {"mean_time", "std_time", "hole_falls", "capped_games"} <= set(part)
    assert len(row["tables"]["curve"]) == 3 and "curve" not in row["observe"]
    assert summary["teacher_best_time"] <= summary["teacher_mean_time"]
    assert summary["capped_games"] == 0 and summary["figure4"]["after_practice_games"] == 1
    assert figure_game(tmp_path, 1).exists()
    assert (tmp_path / "checkpoints" / "k1-t0-tables.npz").exists()
    for name in ("practice_bars.png", "practice_curve.png", "practice_games.png", "summary.json"):
        assert (tmp_path / name).stat().st_size > 0
    with open(tmp_path / "results.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["phase"] for r in rows].count("practice") == 3 and len(rows) == 3 + 2 + 2
    assert json.loads((tmp_path / "summary.json").read_text())["by_demos"] == summary["by_demos"]
    # run again: every unit is read back, none replayed
    stamp = {p.name: p.stat().st_mtime_ns for p in (tmp_path / "trials").glob("*.json")}
    again = run_practice(cfg, tmp_path, jobs=1, progress=False, log=logs.append)
    assert again["by_demos"] == summary["by_demos"]
    assert {p.name: p.stat().st_mtime_ns for p in (tmp_path / "trials").glob("*.json")} == stamp


def test_figure_4_can_have_a_learner_of_its_own_with_version_1(tmp_path: Path) -> None:
    """figure_scale (the paper preset's v1): the panel's games come from a tables learner with that scale,
    practised figure_after games, which is in no bar and no row of results.csv; the bars are unchanged."""
    base = PracticeConfig.from_options(q="tables", **{**TINY, "practice_games": 2, "test_games": 1, "figure_games": 1})
    own = base.model_copy(update={"figure_scale": "v1"})
    assert own.fingerprint() == base.fingerprint()  # a figure setting, like figure_after
    shared = run_practice(base, tmp_path / "shared", jobs=1, progress=False, log=lambda _: None)
    alone = run_practice(own, tmp_path / "own", jobs=1, progress=False, log=lambda _: None)
    assert alone["by_demos"] == shared["by_demos"]
    assert alone["figure4"]["learner"] == "tables, scale v1" and shared["figure4"]["learner"] == "tables"
    assert alone["figure4"]["games"] != shared["figure4"]["games"]  # another learner played them
    assert (tmp_path / "own" / "trials" / "k1-t0-figure-v1.json").exists()
    assert (tmp_path / "own" / "results.csv").read_text() == (tmp_path / "shared" / "results.csv").read_text()
    stamp = {p.name: p.stat().st_mtime_ns for p in (tmp_path / "own" / "trials").glob("*.json")}
    again = run_practice(own, tmp_path / "own", jobs=1, progress=False, log=lambda _: None)
    assert again["figure4"] == alone["figure4"]  # resumed: nothing played again
    assert {p.name: p.stat().st_mtime_ns for p in (tmp_path / "own" / "trials").glob("*.json")} == stamp


def test_a_folder_grows_by_trials_and_the_grown_run_equals_a_fresh_one(tmp_path: Path) -> None:
    small = PracticeConfig.from_options(q="tables", **{**TINY, "practice_games": 2, "test_games": 1})
    big = small.model_copy(update={"trials": 2})
    run_practice(small, tmp_path / "grown", jobs=1, progress=False, log=lambda _: None)
    first = (tmp_path / "grown" / "trials" / "k1-t0-tables.json").stat().st_mtime_ns
    logs: list[str] = []
    grown = run_practice(big, tmp_path / "grown", jobs=1, progress=False, log=logs.append)
    assert "resuming: 2 of 4 units already done" in logs  # trial 0's observe and tables units kept
    assert (tmp_path / "grown" / "trials" / "k1-t0-tables.json").stat().st_mtime_ns == first
    fresh = run_practice(big, tmp_path / "fresh", jobs=1, progress=False, log=lambda _: None)
    for part in ("observe", "tables"):
        for key in ("mean_time", "std_time", "hole_falls", "trials"):
            assert grown["by_demos"]["1"][part][key] == fresh["by_demos"]["1"][part][key]
    # another setting than the trial count is still refused
    with pytest.raises(ExperimentError, match="other settings"):
        run_practice(big.model_copy(update={"test_games": 2}), tmp_path / "grown", jobs=1, progress=False)


def test_the_cost_of_practice_is_per_learner_against_the_observation_agents_games(tmp_path: Path) -> None:
    cfg = PracticeConfig.from_options(q="both", **{**TINY, "practice_games": 2, "test_games": 1})
    speed = run_practice(cfg, tmp_path, jobs=1, progress=False, log=lambda _: None)["speed"]
    assert speed["clock"] == "cpu"  # the worker's own CPU time: what else the machine runs does not count
    paths = {p.stem.rsplit("-", 1)[1]: p for p in (tmp_path / "trials").glob("*.json")}
    units = {part: json.loads(p.read_text()) for part, p in paths.items()}
    assert set(units) == {"observe", "tables", "lwpr"}

    def rates(clock: str) -> dict[str, float]:
        test_key, game_key = ("test_cpu_s", "cpu_s") if clock == "cpu" else ("test_wall_s", "wall_s")
        observe = units["observe"][test_key] / sum(g["play_time"] for g in units["observe"]["games"])
        return {
            part: sum(g[game_key] for g in units[part]["practice"])
            / sum(g["play_time"] for g in units[part]["practice"])
            / observe
            for part in ("tables", "lwpr")
        }

    for part, ratio in rates("cpu").items():
        assert speed["practice_cost_ratio_by_learner"][part] == pytest.approx(ratio, abs=1e-3)
    lo, hi = sorted(speed["practice_cost_ratio_by_learner"].values())
    assert lo - 1e-3 <= speed["practice_cost_ratio"] <= hi + 1e-3  # both learners' games together
    # a trial kept from before CPU time was recorded: it is read back, and the whole run falls back to wall time
    old = {k: v for k, v in units["tables"].items() if k != "test_cpu_s"}
    old["practice"] = [{k: v for k, v in g.items() if k != "cpu_s"} for g in old["practice"]]
    paths["tables"].write_text(json.dumps(old))
    kept = paths["tables"].stat().st_mtime_ns
    speed = run_practice(cfg, tmp_path, jobs=1, progress=False, log=lambda _: None)["speed"]
    assert paths["tables"].stat().st_mtime_ns == kept
    assert speed["clock"] == "wall"
    for part, ratio in rates("wall").items():
        assert speed["practice_cost_ratio_by_learner"][part] == pytest.approx(ratio, abs=1e-3)


def test_practice_options_that_make_no_sense_are_refused(tmp_path: Path) -> None:
    with pytest.raises(ExperimentError, match="--q"):
        PracticeConfig.from_options(q="forest", **TINY)
    with pytest.raises(ValidationError):
        PracticeConfig.from_options(scale="v3", **TINY)
    with pytest.raises(ValidationError):
        PracticeConfig.from_options(reward="fast", **TINY)
    with pytest.raises(ValidationError):
        PracticeConfig(**{**TINY, "practice_games": 0})
    with pytest.raises(LearningError, match="no completed demonstrations"):
        run_practice(
            PracticeConfig(**{**TINY, "demos_dir": str(tmp_path / "empty")}), tmp_path / "out", jobs=1, progress=False
        )


def test_weights_experiment_runs_each_distinct_setting_once(tmp_path: Path) -> None:
    cfg = WeightsConfig(
        demos=1,
        trials=1,
        practice_games=2,
        test_games=1,
        q=["tables"],
        position=[100.0, 10.0],
        velocity=[10.0],
        tilt=[1.0],
    )
    summary = run_weights(cfg, tmp_path, jobs=1, progress=False, log=lambda s: None, draw=draw_weights_figure)
    assert sorted(summary["settings"]) == ["p10-v10-t1", "p100-v10-t1"]  # the defaults once for all three panels
    assert set(summary["by_weight"]["position"]) == {"100", "10"}
    assert summary["by_weight"]["velocity"]["10"] == summary["by_weight"]["position"]["100"]
    assert set(summary["by_weight"]["tilt"]["1"]) == {"observe", "tables"}
    assert (tmp_path / "weights.png").stat().st_size > 0
    assert "position    100" in format_weights_summary(summary)
