"""The shared trial runner: the same records in one process and in several, seeds that depend
only on the trial's key, and a results folder that resumes and refuses other settings."""

from __future__ import annotations

from pathlib import Path

import pytest

from labyrinth_core.experiments.errors import ExperimentError
from labyrinth_core.experiments.trials import TrialFolder, run_trials, trial_seeds


def _square(spec: int) -> dict:
    rng, seeds = trial_seeds(7, (spec,), 2)
    return {"spec": spec, "square": spec * spec, "pick": int(rng.integers(1000)), "seeds": seeds}


@pytest.mark.parametrize("jobs", [1, 2])
def test_every_spec_runs_once_and_each_record_reaches_the_callback(jobs: int) -> None:
    got: list[dict] = []
    run_trials(list(range(5)), _square, got.append, jobs=jobs, progress=False)
    assert sorted(r["spec"] for r in got) == [0, 1, 2, 3, 4]
    assert all(r["square"] == r["spec"] ** 2 for r in got)
    serial: list[dict] = []
    run_trials(list(range(5)), _square, serial.append, jobs=1, progress=False)
    assert sorted(got, key=lambda r: r["spec"]) == serial  # the same records wherever they ran


def test_trial_seeds_depend_on_the_seed_and_the_key_only() -> None:
    assert trial_seeds(0, (2, 1), 3)[1] == trial_seeds(0, (2, 1), 3)[1]
    assert trial_seeds(0, (2, 1), 3)[1] != trial_seeds(0, (1, 2), 3)[1]
    assert trial_seeds(0, (2, 1), 3)[1] != trial_seeds(1, (2, 1), 3)[1]
    assert trial_seeds(0, (2, 1), 2)[1] == trial_seeds(0, (2, 1), 3)[1][:2]


def test_a_worker_error_reaches_the_caller() -> None:
    with pytest.raises(ZeroDivisionError):
        run_trials([1, 0, 2], _inverse, lambda r: None, jobs=2, progress=False)


def _inverse(spec: int) -> float:
    return 1 / spec


def test_the_folder_keeps_finished_trials_and_refuses_other_settings(tmp_path: Path) -> None:
    out = tmp_path / "exp"
    folder = TrialFolder(out, "abc", {"n": 1})
    assert folder.load("t0") is None
    folder.save("t0", {"x": 1})
    (out / "trials" / "t1.json").write_text('{"x": ')  # a trial that did not finish writing
    again = TrialFolder(out, "abc", {"n": 1})
    assert again.load("t0") == {"x": 1} and again.load("t1") is None
    with pytest.raises(ExperimentError, match="other settings"):
        TrialFolder(out, "def", {"n": 2})
    fresh = TrialFolder(out, "def", {"n": 2}, fresh=True)
    assert fresh.load("t0") is None
    a_file = tmp_path / "f"
    a_file.write_text("x")
    with pytest.raises(ExperimentError, match="not a folder"):
        TrialFolder(a_file, "abc", {})
