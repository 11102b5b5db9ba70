"""The compare experiment (Figure 7) on a tiny scale: it writes the curves, the summary and the
figure, resumes from its records, and refuses other settings, unknown and unavailable learners."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
from pydantic import ValidationError

from labyrinth_core.experiments.compare import CompareConfig, first_reaching, run_compare, running_mean
from labyrinth_core.experiments.errors import ExperimentError
from labyrinth_core.learning.direct.config import DirectQConfig
from labyrinth_core.viz.compare_figures import draw_compare_figure

TINY = CompareConfig(
    learners=["direct", "direct-observed"],
    trials=2,
    games={"direct": 3, "direct-observed": 2},
    lockstep=1,
    max_game_seconds=8.0,
)


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    out = tmp_path_factory.mktemp("compare")
    return out, run_compare(TINY, out, jobs=2, progress=False, draw=draw_compare_figure)


def test_a_short_run_writes_the_curves_the_summary_and_the_figure(tiny_run: tuple[Path, dict]) -> None:
    out, summary = tiny_run
    assert set(summary) == {"learners", "wall_seconds", "steps_per_s"}
    d = summary["learners"]["direct"]
    assert set(d) == {
        "games",
        "trials",
        "mean_time",
        "std_time",
        "running_mean",
        "block_means",
        "capped_games",
        "falls_per_game",
        "resets_per_game",
        "policy",
    }
    assert d["block_means"] == [{"games": [1, 3], "mean_time": pytest.approx(np.mean(d["mean_time"]))}]
    # falls and resets per game over the same spans, from the trials' records
    groups = [json.loads(p.read_text()) for p in sorted((out / "trials").glob("direct-t*.json"))]
    assert [len(g["falls"][0]) for g in groups] == [3, 3]  # one trial per group (lockstep 1), 3 games each
    falls = np.array([g["falls"][0] for g in groups], dtype=float)
    assert d["falls_per_game"] == [{"games": [1, 3], "falls_per_game": pytest.approx(falls.mean())}]
    # what learning did to the tables, added up over the groups
    policy = d["policy"]
    assert policy["cells"] == sum(sum(g["table_cells"]) for g in groups) > 0
    assert 0 < policy["actions_tried"] == sum(policy["q_minus_init_counts"]) <= 9 * policy["cells"]
    assert (d["games"], d["trials"], len(d["mean_time"]), len(d["std_time"])) == (3, 2, 3, 3)
    assert summary["learners"]["direct-observed"]["games"] == 2
    assert all(t >= 8.0 - 1e-9 for t in d["mean_time"])  # 8 s is far too short to finish: every game capped
    assert d["capped_games"] == 6
    assert summary["steps_per_s"] > 0
    assert json.loads((out / "summary.json").read_text()) == summary
    rows = list(csv.DictReader((out / "curves.csv").open()))
    assert [r["learner"] for r in rows] == ["direct"] * 3 + ["direct-observed"] * 2
    assert float(rows[0]["mean_time"]) == pytest.approx(d["mean_time"][0], rel=1e-5)
    assert (out / "fig7.png").stat().st_size > 10_000
    assert not list((out / "checkpoints").glob("*.npz"))  # finished groups keep their records only


def test_the_run_resumes_from_its_records_and_refuses_other_settings(tiny_run: tuple[Path, dict]) -> None:
    out, summary = tiny_run
    logs: list[str] = []
    again = run_compare(TINY, out, jobs=1, progress=False, log=logs.append)
    assert again["learners"] == summary["learners"] and again["steps_per_s"] == 0.0  # nothing ran again
    with pytest.raises(ExperimentError, match="other settings"):
        run_compare(TINY.model_copy(update={"seed": 1}), out, jobs=1, progress=False)
    with pytest.raises(ExperimentError, match="other settings"):  # the direct learner's own settings count too
        run_compare(
            TINY.model_copy(update={"direct": DirectQConfig(hole_ends_lookahead=False)}), out, jobs=1, progress=False
        )


def test_a_folder_made_before_a_direct_setting_was_added_still_resumes() -> None:
    import hashlib

    from labyrinth_core.strict_json import dumps_json

    # what a folder made before DirectQConfig.reset_reward existed holds as its fingerprint
    before = TINY.model_dump(mode="json", exclude={"running_window"})
    before["games"] = {n: TINY.games_of(n) for n in TINY.learners}
    del before["direct"]["reset_reward"]
    for added_since in ("preset", "learner", "practice"):  # the presets' fields (issue 28), at their defaults
        del before[added_since]
    assert TINY.fingerprint() == hashlib.sha256(dumps_json(before, sort_keys=True).encode()).hexdigest()[:16]
    # the setting used is another experiment
    other = TINY.model_copy(update={"direct": DirectQConfig(reset_reward=-1000.0)})
    assert other.fingerprint() != TINY.fingerprint()


def test_unknown_learners_are_refused(tmp_path: Path) -> None:
    with pytest.raises(ValidationError, match="unknown learner 'straight'"):
        CompareConfig(learners=["direct", "straight"])
    with pytest.raises(ValidationError, match="not among the learners"):
        CompareConfig(learners=["direct"], games={"primitives": 3})


def test_the_primitive_learners_curves_are_the_practice_experiments_own(tmp_path: Path) -> None:
    from labyrinth_core.experiments.compare import _practice_config
    from labyrinth_core.experiments.practice import run_practice

    cfg = CompareConfig(
        learners=["primitives", "primitives2"],
        trials=2,
        games={"primitives": 3, "primitives2": 3},
        observed_games=2,
        max_game_seconds=20.0,
    )
    summary = run_compare(cfg, tmp_path / "cmp", jobs=1, progress=False)
    for name in cfg.learners:
        s = summary["learners"][name]
        assert s["games"] == 3 and s["trials"] == 2 and len(s["mean_time"]) == 3
        practice = run_practice(
            _practice_config(cfg, name), tmp_path / name, jobs=1, progress=False, log=lambda _: None
        )
        assert s["mean_time"] == pytest.approx(practice["by_demos"]["2"]["tables"]["curve"], abs=1e-3)  # rounded there
    # the two rewards are different learners: their curves are not the same numbers
    assert _practice_config(cfg, "primitives").practice.reward.kind == "paper"
    assert _practice_config(cfg, "primitives2").practice.reward.kind == "direct"


def test_a_primitive_learners_groups_made_with_other_learner_settings_are_run_again(tmp_path: Path) -> None:
    # The observation and practice learners' settings are not CompareConfig's (their defaults live in the code):
    # each group keeps its practice experiment's fingerprint, and a resume runs the groups whose differs again.
    cfg = CompareConfig(
        learners=["direct", "primitives"],
        trials=2,
        games={"direct": 2, "primitives": 2},
        lockstep=1,
        observed_games=2,
        max_game_seconds=20.0,
    )
    out = tmp_path / "cmp"
    first = run_compare(cfg, out, jobs=1, progress=False, log=lambda _: None)
    files = {p.name: p for p in (out / "trials").glob("*.json")}
    assert sorted(files) == ["direct-t0-0.json", "direct-t1-1.json", "primitives-t0-0.json", "primitives-t1-1.json"]
    made_by_another = json.loads(files["primitives-t1-1.json"].read_text())
    made_by_another["settings"] = "0123456789abcdef"  # a learner whose defaults have changed since
    files["primitives-t1-1.json"].write_text(json.dumps(made_by_another))
    made_before = json.loads(files["primitives-t0-0.json"].read_text())
    del made_before["settings"]  # a group from before the settings were kept
    files["primitives-t0-0.json"].write_text(json.dumps(made_before))
    stamps = {name: p.stat().st_mtime_ns for name, p in files.items()}
    logs: list[str] = []
    again = run_compare(cfg, out, jobs=1, progress=False, log=logs.append)
    assert (
        "primitives: 2 of its groups were made with other learner settings (or before they were kept): "
        "running them again" in logs
    )
    assert {name: p.stat().st_mtime_ns == stamps[name] for name, p in files.items()} == {
        "direct-t0-0.json": True,
        "direct-t1-1.json": True,
        "primitives-t0-0.json": False,
        "primitives-t1-1.json": False,
    }  # the direct learner's groups kept
    assert again["learners"] == first["learners"]  # the same learner: the same curves


def test_the_mean_over_spans_of_games_stops_where_the_curve_does() -> None:
    from labyrinth_core.experiments.compare import block_means, format_summary

    curve = np.arange(1.0, 151.0)  # game g took g seconds
    assert block_means(curve) == [
        {"games": [1, 10], "mean_time": 5.5},
        {"games": [11, 100], "mean_time": 55.5},
        {"games": [101, 150], "mean_time": 125.5},
    ]
    one = {
        "games": 150,
        "trials": 1,
        "running_mean": curve.tolist(),
        "capped_games": 0,
        "block_means": block_means(curve),
    }
    text = format_summary({"learners": {"direct": one}, "wall_seconds": 1.0, "steps_per_s": 1.0}, 100.0)
    assert "1-10" in text and "101-150" in text and "125.5" in text


def test_the_running_average_and_the_first_game_at_a_level() -> None:
    assert running_mean(np.array([4.0, 2.0, 6.0, 0.0]), 2).tolist() == [4.0, 3.0, 4.0, 3.0]
    assert first_reaching([9.0, 5.0, 3.0, 4.0], 4.0) == 3
    assert first_reaching([9.0, 5.0], 1.0) is None


def test_a_summary_of_records_made_before_falls_were_kept_leaves_them_out() -> None:
    from labyrinth_core.experiments.compare import summarise

    cfg = CompareConfig(learners=["direct"], trials=2, games={"direct": 2})
    new = {
        "learner": "direct",
        "trials": [0],
        "time": [[30.0, 20.0]],
        "completed": [[True, True]],
        "falls": [[2, 0]],
        "resets": [[0, 1]],
        "steps": 0,
    }
    old = {"learner": "direct", "trials": [1], "time": [[40.0, 10.0]], "completed": [[True, True]], "steps": 0}
    both = summarise(cfg, [new, dict(new, trials=[1], falls=[[0, 0]])], 1.0, 0)["learners"]["direct"]
    assert both["falls_per_game"] == [{"games": [1, 2], "falls_per_game": 0.5}]
    assert both["resets_per_game"] == [{"games": [1, 2], "resets_per_game": 0.5}]
    assert "policy" not in both  # no group gave its table's stats
    mixed = summarise(cfg, [new, old], 1.0, 0)["learners"]["direct"]
    assert "falls_per_game" not in mixed and "resets_per_game" not in mixed  # not known for every game
    assert mixed["block_means"] == [{"games": [1, 2], "mean_time": 25.0}]
