"""One way to run an experiment's trials: seeded, in parallel, resumable.

An experiment is a list of trial specs (small picklable values) and a pure function that turns
one spec into a JSON-able record. `run_trials` runs that function in worker processes and hands
each record, as it finishes, to a callback in the calling process; `TrialFolder` keeps every
finished record on disk at once, so an interrupted experiment resumes where it stopped; and
`trial_seeds` derives a trial's random picks and test-game seeds from the experiment's seed.
Where the trials run is an executor's business (experiments.executors: local processes or Ray).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, TypeVar

import numpy as np

from ..demos.atomic import atomic_write_text
from ..errors import LabyrinthError

if TYPE_CHECKING:
    from .executors import Executor

Spec = TypeVar("Spec")
Record = TypeVar("Record")


class ExperimentError(LabyrinthError):
    pass


def trial_seeds(seed: int, key: Sequence[int], games: int) -> tuple[np.random.Generator, list[int]]:
    """The generator that makes a trial's random picks, and its test games' seeds.

    `key` names the trial within the experiment (e.g. (demonstrations, trial number)): the
    same seed and key always give the same trial, whatever else the experiment runs."""
    ss = np.random.SeedSequence([seed, *key])
    pick, games_ss = ss.spawn(2)
    return np.random.default_rng(pick), [int(s) for s in games_ss.generate_state(games)]


def run_trials(
    specs: Sequence[Spec], work: Callable[[Spec], Record], on_result: Callable[[Record], None], *, jobs: int = 2,
    progress: bool = True, desc: str = "trials", executor: Executor | None = None,
) -> None:
    """Run `work(spec)` for every spec and pass each record to `on_result` as it comes (in any order).

    `work` must be picklable (a module-level function, or a functools.partial of one): it runs on
    `executor` (by default `LocalExecutor(jobs)`: with `jobs` > 1 and more than one spec, that many
    forked processes). On Ctrl-C or an error the workers are stopped; the records already passed on
    stay passed on."""
    from tqdm import tqdm

    from .executors import LocalExecutor  # executors imports this module's ExperimentError

    bar = tqdm(total=len(specs), desc=desc, unit="trial", disable=not progress or not specs)
    try:
        with (executor or LocalExecutor(jobs)).map_unordered(work, specs) as results:
            for record in results:
                on_result(record)
                bar.update(1)
    finally:
        bar.close()


class TrialFolder:
    """An experiment's output folder: its settings in config.json, each finished trial's record
    in trials/<name>.json. Opening it with other settings than it holds is refused, so the
    records of two experiments never mix."""

    def __init__(self, out: Path, fingerprint: str, config: dict, fresh: bool = False) -> None:
        self.out = out
        if out.exists() and not out.is_dir():
            raise ExperimentError(f"the results folder {out} exists and is not a folder")
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ExperimentError(f"cannot create the results folder {out}: {exc.strerror or exc}") from None
        state_path = out / "config.json"
        if state_path.exists() and not fresh:
            try:
                old = json.loads(state_path.read_text()).get("fingerprint")
            except (OSError, json.JSONDecodeError):
                old = None
            if old != fingerprint:
                raise ExperimentError(f"{out} holds an experiment with other settings: use another folder, or fresh=True to discard it")
        if fresh and (out / "trials").exists():
            for p in (out / "trials").glob("*.json"):
                p.unlink()
        atomic_write_text(state_path, json.dumps({"fingerprint": fingerprint, "config": config}, indent=1))

    def _path(self, name: str) -> Path:
        return self.out / "trials" / f"{name}.json"

    def load(self, name: str) -> dict | None:
        """The trial's record, or None if it has not finished (or did not finish writing)."""
        try:
            return json.loads(self._path(name).read_text())
        except (OSError, json.JSONDecodeError):
            return None

    def save(self, name: str, record: dict) -> None:
        atomic_write_text(self._path(name), json.dumps(record))
