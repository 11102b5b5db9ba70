"""What the practice learner needs of a Q representation (local tables or LWPR models)."""

from __future__ import annotations

from typing import Protocol

import numpy as np


class QFunction(Protocol):
    """Q_i(q) for every stored experience i, indexed by the query's position relative to x_i.

    `relative` rows are q - x_i in the memory's -1..1 scaled units (unweighted), one row per
    experience in `candidates`."""

    def values(self, relative: np.ndarray, candidates: np.ndarray) -> np.ndarray:
        """Q of each candidate experience at its relative query (C where nothing was learned)."""
        ...

    def update(
        self,
        relative: np.ndarray,
        candidates: np.ndarray,
        targets: np.ndarray,
        alpha: float,
        current: np.ndarray | None = None,
    ) -> None:
        """Q <- Q + alpha (target - Q) for each candidate at its relative query (Eq. 5). `current`, when given,
        is what `values` gives there now (NaN where the caller does not know it), so it need not be asked again."""
        ...

    def learned(self) -> np.ndarray:
        """The experiences (sorted indices) whose Q may differ from C anywhere; every other Q is C."""
        ...

    def state(self) -> tuple[dict[str, np.ndarray], dict]:
        """Arrays and JSON-able settings that the class's `load(arrays, meta)` restores exactly."""
        ...
