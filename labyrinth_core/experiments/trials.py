"""One way to run an experiment's trials: seeded, in parallel, resumable.

An experiment is a list of trial specs (small picklable values) and a pure function that turns
one spec into a JSON-able record. `run_trials` runs that function in worker processes and hands
each record, as it finishes, to a callback in the calling process; `TrialFolder` keeps every
finished record on disk at once, so an interrupted experiment resumes where it stopped; and
`trial_seeds` derives a trial's random picks and test-game seeds from the experiment's seed.
Where the trials run is an executor's business (experiments.executors: local processes or Ray).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TypeVar

import numpy as np
from pydantic import BaseModel, ConfigDict, ValidationError
from tqdm import tqdm

from ..demos.atomic import atomic_write_text
from ..files import read_regular_file
from ..strict_json import dumps_json, parse_json
from .errors import ExperimentError
from .executors import Executor, LocalExecutor

Spec = TypeVar("Spec")
Record = TypeVar("Record")


def trial_seeds(seed: int, key: Sequence[int], games: int) -> tuple[np.random.Generator, list[int]]:
    """The generator that makes a trial's random picks, and its test games' seeds.

    `key` names the trial within the experiment (e.g. (demonstrations, trial number)): the
    same seed and key always give the same trial, whatever else the experiment runs."""
    ss = np.random.SeedSequence([seed, *key])
    pick, games_ss = ss.spawn(2)
    return np.random.default_rng(pick), [int(s) for s in games_ss.generate_state(games)]


def run_trials(
    specs: Sequence[Spec],
    work: Callable[[Spec], Record],
    on_result: Callable[[Record], None],
    *,
    jobs: int = 2,
    progress: bool = True,
    desc: str = "trials",
    executor: Executor | None = None,
) -> None:
    """Run `work(spec)` for every spec and pass each record to `on_result` as it comes (in any order).

    `work` must be picklable (a module-level function, or a functools.partial of one): it runs on
    `executor` (by default `LocalExecutor(jobs)`: with `jobs` > 1 and more than one spec, that many
    forked processes). On Ctrl-C or an error the workers are stopped; the records already passed on
    stay passed on."""
    bar = tqdm(total=len(specs), desc=desc, unit="trial", disable=not progress or not specs)
    try:
        with (executor or LocalExecutor(jobs)).map_unordered(work, specs) as results:
            for record in results:
                on_result(record)
                bar.update(1)
    finally:
        bar.close()


# A trial's record is a few KiB; anything this large is not one.
MAX_TRIAL_FILE_BYTES = 16 << 20


class ResumeRefused(ExperimentError):
    """A results folder holds trials made with other settings or other inputs (or that cannot be told).

    `problem` says what differs; the message ends with what to do in the library's terms
    (`fresh=True`), and a command line says its own flags instead."""

    def __init__(self, out: Path, problem: str) -> None:
        self.out, self.problem = out, problem
        super().__init__(f"{problem}: use another folder, or fresh=True to discard it")


class FolderState(BaseModel):
    """config.json: what the folder's trials were made with."""

    model_config = ConfigDict(extra="forbid")

    fingerprint: str
    config: dict
    inputs: dict[str, str] | None = None  # input name -> content hash; None: the experiment reads no files


def describe_input_changes(before: Mapping[str, str], now: Mapping[str, str], most: int = 3) -> str:
    """'2 added (a, b), 1 changed (c)': how two sets of inputs (name -> content hash) differ."""
    parts = []
    for verb, names in (
        ("added", sorted(now.keys() - before.keys())),
        ("removed", sorted(before.keys() - now.keys())),
        ("changed", sorted(n for n in before.keys() & now.keys() if before[n] != now[n])),
    ):
        if names:
            more = f" and {len(names) - most} more" if len(names) > most else ""
            parts.append(f"{len(names)} {verb} ({', '.join(names[:most])}{more})")
    return ", ".join(parts)


class TrialFolder:
    """An experiment's output folder: its settings (and inputs) in config.json, each finished trial's
    record in trials/<name>.json. Opening it with other settings, or on other inputs, than it holds
    is refused (`ResumeRefused`), so the records of two experiments never mix.

    `inputs` maps each input file's name to its content hash (the demonstrations an experiment
    learns from): one added, removed or rewritten since the trials were made refuses the resume.
    `record` is the pydantic model a trial's record must fit: a trial file that does not (empty,
    truncated, not a regular file, too large) counts as not finished and is run again."""

    def __init__(
        self,
        out: Path,
        fingerprint: str,
        config: dict,
        fresh: bool = False,
        *,
        inputs: Mapping[str, str] | None = None,
        record: type[BaseModel] | None = None,
    ) -> None:
        self.out = out
        self.record = record
        if out.exists() and not out.is_dir():
            raise ExperimentError(f"the results folder {out} exists and is not a folder")
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ExperimentError(f"cannot create the results folder {out}: {exc.strerror or exc}") from None
        state = FolderState(fingerprint=fingerprint, config=config, inputs=None if inputs is None else dict(inputs))
        if fresh:
            self._discard_trials()
        else:
            self._check_resume(state)
        self.write_text("config.json", dumps_json(state.model_dump(), indent=1))

    def _check_resume(self, state: FolderState) -> None:
        """Refuse to go on with trials that were made with other settings or inputs."""
        path = self.out / "config.json"
        if not os.path.lexists(path):
            if self._trial_files():
                raise ResumeRefused(self.out, f"{self.out} holds trials but no config.json to tell what made them")
            return
        try:
            old = FolderState.model_validate(
                parse_json(read_regular_file(path, MAX_TRIAL_FILE_BYTES, "settings file", ExperimentError))
            )
        except ExperimentError as exc:  # not a regular file, too large
            raise ResumeRefused(self.out, str(exc)) from None
        except ValidationError:
            raise ResumeRefused(self.out, f"{path} is not an experiment's settings file") from None
        except ValueError as exc:
            raise ResumeRefused(self.out, f"{path} is not valid JSON ({exc})") from None
        if old.fingerprint != state.fingerprint:
            raise ResumeRefused(self.out, f"{self.out} holds an experiment with other settings")
        if old.inputs != state.inputs:
            if old.inputs is None or state.inputs is None:
                raise ResumeRefused(self.out, f"{self.out} holds trials whose inputs were not recorded")
            changed = describe_input_changes(old.inputs, state.inputs)
            raise ResumeRefused(self.out, f"{self.out} holds trials made on other inputs: since then {changed}")

    def _trial_files(self) -> list[Path]:
        try:
            return sorted((self.out / "trials").glob("*.json"))
        except OSError:
            return []

    def _discard_trials(self) -> None:
        for p in self._trial_files():
            try:
                p.unlink()
            except OSError as exc:
                raise ExperimentError(f"cannot discard the trial file {p}: {exc.strerror or exc}") from None

    def _path(self, name: str) -> Path:
        return self.out / "trials" / f"{name}.json"

    def load(self, name: str) -> dict | None:
        """The trial's record, or None if it has not finished (or its file is damaged: run it again)."""
        try:
            data = parse_json(read_regular_file(self._path(name), MAX_TRIAL_FILE_BYTES, "trial file", ExperimentError))
            if not isinstance(data, dict):
                return None
            if self.record is not None:
                self.record.model_validate(data)
        except (ExperimentError, ValueError):  # pydantic's ValidationError is a ValueError
            return None
        return data

    def save(self, name: str, record: dict) -> None:
        self.write_text(f"trials/{name}.json", dumps_json(record))

    def write_text(self, name: str, text: str) -> Path:
        """Write one of the folder's files atomically (`name` relative to the folder).

        The folder is the experiment's own: a damaged entry under that name that is not a regular
        file (a FIFO, a link to a device) is removed first rather than written through."""
        path = self.out / name
        try:
            if os.path.lexists(path) and not path.is_dir() and not path.is_file():
                path.unlink()
            return atomic_write_text(path, text)
        except OSError as exc:
            raise ExperimentError(f"cannot write {path}: {exc.strerror or exc}") from None
