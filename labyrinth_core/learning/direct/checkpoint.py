"""A lockstep run saved at game boundaries: every learner's games so far and its cells, as npz arrays.

No pickle: numbers only, and the settings' fingerprint, so a checkpoint is never resumed under
other settings.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ...demos.atomic import atomic_output
from ...errors import LabyrinthError
from .lockstep import GameRecord, LearnerRun
from .table import QTable


class CheckpointError(LabyrinthError):
    pass


def save_checkpoint(path: Path, fingerprint: str, runs: Sequence[LearnerRun], table: QTable) -> None:
    keys, q = table.export(copy=False)  # written straight from the table: no copy of it in memory
    arrays: dict[str, np.ndarray] = {"fingerprint": np.array(fingerprint), "keys": keys, "q": q}
    for b, run in enumerate(runs):
        arrays[f"time{b}"] = np.array([g.time for g in run.played], dtype=np.float64)
        arrays[f"completed{b}"] = np.array([g.completed for g in run.played], dtype=bool)
        arrays[f"steps{b}"] = np.array([g.steps for g in run.played], dtype=np.int64)
        if all(g.falls is not None and g.resets is not None for g in run.played):
            arrays[f"falls{b}"] = np.array([g.falls for g in run.played], dtype=np.int64)
            arrays[f"resets{b}"] = np.array([g.resets for g in run.played], dtype=np.int64)
    with atomic_output(path) as f:
        np.savez(f, **arrays)


def load_checkpoint(path: Path, fingerprint: str, runs: Sequence[LearnerRun], table: QTable) -> None:
    """Put the checkpoint's games into `runs` and its cells into `table` (both fresh)."""
    try:
        with np.load(path, allow_pickle=False) as z:
            if str(z["fingerprint"]) != fingerprint:
                raise CheckpointError(
                    f"the checkpoint {path} was made with other settings: use another folder, or --restart to discard it"
                )
            for b, run in enumerate(runs):
                n = len(z[f"time{b}"])
                # A checkpoint from before falls were recorded has none: its games' falls stay unknown.
                falls = z[f"falls{b}"].tolist() if f"falls{b}" in z.files else [None] * n
                resets = z[f"resets{b}"].tolist() if f"resets{b}" in z.files else [None] * n
                run.played[:] = [
                    GameRecord(*g)
                    for g in zip(
                        z[f"time{b}"].tolist(), z[f"completed{b}"].tolist(), z[f"steps{b}"].tolist(), falls, resets
                    )
                ]
            table.load(z["keys"], z["q"])
    except (OSError, KeyError, ValueError) as exc:
        raise CheckpointError(f"cannot read the checkpoint {path}: {exc}") from None
