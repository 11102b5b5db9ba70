"""The direct learner's checkpoint: one format, read and written by `experiment compare` (an npz
file per lockstep group) and by practice sessions (the arrays in the sessions database).

The state is named arrays, numbers only (no pickle): the table's cells (`keys`, `q`) and each
learner b's games so far (`time{b}`, `completed{b}`, `steps{b}`, and `falls{b}`, `resets{b}`
when every game has them). A file adds the settings' `fingerprint`, so it is never resumed under
other settings, and is written atomically. A session's checkpoint from before this format (one
learner, named `time`, `completed`, `steps`, without falls and resets) still loads.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from ...demos.atomic import atomic_output
from ...errors import LabyrinthError, one_line
from ...files import not_regular_reason
from .lockstep import GameRecord, LearnerRun
from .table import QTable

GAME_FIELDS = ("time", "completed", "steps")
COUNT_FIELDS = ("falls", "resets")  # left out of a checkpoint unless every game has them
_DTYPES = {"time": np.float64, "completed": bool, "steps": np.int64, "falls": np.int64, "resets": np.int64}


class CheckpointError(LabyrinthError):
    pass


def state_arrays(runs: Sequence[LearnerRun], table: QTable, copy: bool = True) -> dict[str, np.ndarray]:
    """The learners' games and the table's cells as named arrays (the table's own arrays if not `copy`:
    valid until the table changes)."""
    keys, q = table.export(copy=copy)
    arrays: dict[str, np.ndarray] = {"keys": keys, "q": q}
    for b, run in enumerate(runs):
        fields = GAME_FIELDS
        if all(g.falls is not None and g.resets is not None for g in run.played):
            fields += COUNT_FIELDS
        for name in fields:
            arrays[f"{name}{b}"] = np.array([getattr(g, name) for g in run.played], dtype=_DTYPES[name])
    return arrays


def load_state(arrays: Mapping[str, np.ndarray], runs: Sequence[LearnerRun], table: QTable) -> None:
    """Put the games of `state_arrays` into `runs` and its cells into `table` (both fresh);
    CheckpointError with one line if they do not fit."""
    # a session's checkpoint from before the one format: its single learner's arrays carry no index
    legacy = len(runs) == 1 and "time0" not in arrays and "time" in arrays
    try:
        for b, run in enumerate(runs):
            suffix = "" if legacy else str(b)
            columns = [arrays[f"{name}{suffix}"].tolist() for name in GAME_FIELDS]
            n = len(columns[0])
            # games from before falls and resets were recorded have none: theirs stay unknown
            columns += [
                arrays[f"{name}{suffix}"].tolist() if f"{name}{suffix}" in arrays else [None] * n
                for name in COUNT_FIELDS
            ]
            if any(len(c) != n for c in columns):
                raise ValueError(f"learner {b}'s game arrays differ in length")
            run.played[:] = [GameRecord(*g) for g in zip(*columns)]
        table.load(arrays["keys"], arrays["q"])
    except KeyError as exc:
        raise CheckpointError(f"the checkpoint has no array {exc}") from None
    except (ValueError, TypeError) as exc:
        raise CheckpointError(f"the checkpoint's arrays do not fit: {one_line(exc)}") from None


def save_checkpoint(path: Path, fingerprint: str, runs: Sequence[LearnerRun], table: QTable) -> None:
    # written straight from the table: no copy of it in memory
    arrays = {"fingerprint": np.array(fingerprint), **state_arrays(runs, table, copy=False)}
    with atomic_output(path) as f:
        np.savez(f, **arrays)


def load_checkpoint(path: Path, fingerprint: str, runs: Sequence[LearnerRun], table: QTable) -> None:
    """Put the checkpoint's games into `runs` and its cells into `table` (both fresh)."""

    def check(info: os.stat_result) -> None:
        kind = not_regular_reason(info.st_mode)
        if kind is not None:  # np.load would wait on a FIFO for ever
            raise CheckpointError(f"the checkpoint {path} is {kind}, not a checkpoint file")

    try:
        check(os.stat(path))
        # O_NONBLOCK: if a FIFO replaced the file since the check, opening it must not wait for a writer
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
        with os.fdopen(fd, "rb") as fh:
            check(os.fstat(fh.fileno()))  # the file opened, which is what will be read
            if fh.read(4) != b"PK\x03\x04":  # else np.load would take it for a pickle
                raise CheckpointError(f"cannot read the checkpoint {path}: not an npz file")
            fh.seek(0)
            with np.load(fh, allow_pickle=False) as z:
                if "fingerprint" not in z.files or str(z["fingerprint"]) != fingerprint:
                    raise CheckpointError(
                        f"the checkpoint {path} was made with other settings: use another folder, or --restart "
                        "to discard it"
                    )
                arrays = {name: z[name] for name in z.files}
    except CheckpointError:
        raise
    except ValueError as exc:
        if "pickle" in str(exc):  # numpy's advice (allow_pickle=True) would run code from the file
            raise CheckpointError(
                f"the checkpoint {path} holds Python objects; a checkpoint holds plain arrays only"
            ) from None
        raise CheckpointError(f"cannot read the checkpoint {path}: {one_line(exc)}") from None
    except Exception as exc:  # noqa: BLE001 - zip, zlib and .npy header errors all mean a damaged file
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else one_line(exc)
        raise CheckpointError(f"cannot read the checkpoint {path}: {reason}") from None
    try:
        load_state(arrays, runs, table)
    except CheckpointError as exc:
        raise CheckpointError(f"{path}: {exc}") from None
