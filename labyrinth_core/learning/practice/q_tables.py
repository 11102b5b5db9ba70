"""Local tables: each experience's Q_i(q) as a sparse table of 5^6 cells over q - x_i.

All cells of all experiences live in one sorted array of keys (experience * 5^6 + cell) with
their values beside it, so looking up many experiences at once is a few vectorised steps and one
`np.searchsorted`; a cell exists only once it has been updated (it starts from C).
"""

from __future__ import annotations

import numpy as np

from .config import CELLS_PER_DIM, CellEdges

CELLS = CELLS_PER_DIM**6


class TableQ:
    def __init__(self, c: float, edges: CellEdges) -> None:
        self.c = float(c)
        self.edges = edges
        self._edges = np.array(edges.per_dimension(), dtype=float)  # (6, 4)
        self._place = CELLS_PER_DIM ** np.arange(6)
        self.keys = np.empty(0, dtype=np.int64)
        self.q = np.empty(0, dtype=float)

    def cells(self, relative: np.ndarray) -> np.ndarray:
        """The cell (0..5^6-1) of each relative query row."""
        relative = np.asarray(relative, dtype=float).reshape(-1, 6)
        index = (relative[:, :, None] >= self._edges).sum(axis=2)  # edges at or below: the cell, 0..4
        return index @ self._place

    def _find(self, keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        pos = self.keys.searchsorted(keys)
        if not len(self.keys):
            return pos, np.zeros(len(keys), dtype=bool)
        # past the end: compared with the last key, which is smaller, so not found
        found = self.keys[np.minimum(pos, len(self.keys) - 1)] == keys
        return pos, found

    def values(self, relative: np.ndarray, candidates: np.ndarray) -> np.ndarray:
        out = np.full(len(candidates), self.c)
        if len(self.keys):
            keys = np.asarray(candidates, dtype=np.int64) * CELLS + self.cells(relative)
            pos, found = self._find(keys)
            out[found] = self.q[pos[found]]
        return out

    def update(
        self,
        relative: np.ndarray,
        candidates: np.ndarray,
        targets: np.ndarray,
        alpha: float,
        current: np.ndarray | None = None,
    ) -> None:
        # `current` is not needed: the cells' positions are looked up anyway, and the values come with them
        keys = np.asarray(candidates, dtype=np.int64) * CELLS + self.cells(relative)
        targets = np.asarray(targets, dtype=float)
        pos, found = self._find(keys)
        if not found.all():  # cells created on their first update, holding C
            self._insert(np.sort(keys[~found]))
            pos = self.keys.searchsorted(keys)
        # One experience appears once per update (the subgoal's experiences are distinct).
        self.q[pos] += alpha * (targets - self.q[pos])

    def _insert(self, new: np.ndarray) -> None:
        """New cells (sorted keys not in the table yet) in their places, holding C: what np.insert
        does, without its overhead (the tables grow on most updates)."""
        at = self.keys.searchsorted(new) + np.arange(len(new))  # their places in the grown table
        old = np.ones(len(self.keys) + len(new), dtype=bool)
        old[at] = False
        keys = np.empty(len(old), dtype=np.int64)
        keys[at] = new
        keys[old] = self.keys
        q = np.empty(len(old))
        q[at] = self.c
        q[old] = self.q
        self.keys, self.q = keys, q

    def learned(self) -> np.ndarray:
        return np.unique(self.keys // CELLS)

    def cell_count(self, experience: int | None = None) -> int:
        """Cells created so far (of one experience, or of all)."""
        if experience is None:
            return len(self.keys)
        lo, hi = np.searchsorted(self.keys, [experience * CELLS, (experience + 1) * CELLS])
        return int(hi - lo)

    def state(self) -> tuple[dict[str, np.ndarray], dict]:
        return (
            {"keys": self.keys.copy(), "q": self.q.copy()},
            {"kind": "tables", "c": self.c, "edges": self.edges.model_dump(mode="json")},
        )

    @classmethod
    def load(cls, arrays: dict[str, np.ndarray], meta: dict) -> TableQ:
        table = cls(meta["c"], CellEdges.model_validate(meta["edges"]))
        keys = np.asarray(arrays["keys"], dtype=np.int64)
        q = np.asarray(arrays["q"], dtype=float)
        if keys.shape != q.shape or np.any(np.diff(keys) <= 0) or not np.all(np.isfinite(q)):
            raise ValueError("a Q table checkpoint needs increasing keys and one finite value per key")
        table.keys, table.q = keys, q
        return table
