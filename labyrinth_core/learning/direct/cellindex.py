"""Cell keys to rows of the Q array, for tens of millions of cells: the young cells in a dict, the old ones
in two sorted arrays.

A Python dict entry costs ≈ 100 bytes (its slot, and int objects for the key and the row); a
cell in the sorted arrays costs 12 (an int64 key, an int32 row). A lookup asks the dict first
(one `dict.get` per key) and then the sorted keys (one `searchsorted` for all keys at once);
when the dict holds more than an eighth of the old cells (at least `YOUNG_MIN`), it is merged
into the arrays, so the dict never holds more than ≈ 1/9 of the cells, and the merges, each
linear in the cells, cost a constant number of passes per cell over a run.
"""

from __future__ import annotations

import sys
from itertools import repeat

import numpy as np

YOUNG_MIN = 1 << 12  # cells the dict may hold before its first merge
YOUNG_SHARE = 8  # after that, it may hold up to this fraction (1 / YOUNG_SHARE) of the old cells
_END = np.iinfo(np.int64).max  # a last sorted key above every real one: a search never runs off the end


class CellIndex:
    """Distinct int keys (≥ 0) to rows 1, 2, ... (0: not in the index)."""

    def __init__(self) -> None:
        self.young: dict[int, int] = {}
        self._old_keys = np.array([_END], dtype=np.int64)  # sorted, _END last
        self._old_rows = np.array([0], dtype=np.int32)
        self._limit = YOUNG_MIN

    def __len__(self) -> int:
        return len(self.young) + len(self._old_keys) - 1

    def get(self, key: int) -> int:
        """The row of one key, 0 if absent."""
        row = self.young.get(key)
        if row is not None:
            return row
        i = int(self._old_keys.searchsorted(key))
        return int(self._old_rows[i]) if self._old_keys[i] == key else 0

    def rows_of(self, keys: np.ndarray) -> np.ndarray:
        """The rows of B keys (int64), 0 for those absent, as intp."""
        rows = np.fromiter(map(self.young.get, keys.tolist(), repeat(0)), dtype=np.intp, count=len(keys))
        old = self._old_keys
        if len(old) > 1:
            at = old.searchsorted(keys)
            np.add(rows, self._old_rows.take(at), out=rows, where=old.take(at) == keys)  # young or old, not both
        return rows

    def add(self, keys: list[int], rows: list[int]) -> None:
        """Keys not in the index yet, with their rows."""
        self.young.update(zip(keys, rows))
        if len(self.young) > self._limit:
            self._merge()

    def _merge(self) -> None:
        young = self.young
        keys = np.fromiter(young.keys(), dtype=np.int64, count=len(young))
        rows = np.fromiter(young.values(), dtype=np.int32, count=len(young))
        order = keys.argsort()
        keys, rows = keys[order], rows[order]
        at = self._old_keys.searchsorted(keys)
        self._old_keys = np.insert(self._old_keys, at, keys)
        self._old_rows = np.insert(self._old_rows, at, rows)
        self.young = {}
        self._limit = max(YOUNG_MIN, len(self._old_keys) // YOUNG_SHARE)

    def load(self, keys: np.ndarray) -> None:
        """An empty index takes these distinct keys as rows 1, 2, ... in order."""
        if len(self):
            raise ValueError("the index already has keys")
        if len(keys) and keys.max() >= _END:
            raise ValueError("keys must be below 2**63 - 1")
        order = keys.argsort()
        self._old_keys = np.append(keys[order].astype(np.int64), _END)
        self._old_rows = np.append((order + 1).astype(np.int32), np.int32(0))
        self._limit = max(YOUNG_MIN, len(keys) // YOUNG_SHARE)

    def keys_by_row(self) -> np.ndarray:
        """The keys of rows 1, 2, ..., n, in that order."""
        out = np.empty(len(self) + 1, dtype=np.int64)
        out[self._old_rows] = self._old_keys
        young = self.young
        out[np.fromiter(young.values(), dtype=np.intp, count=len(young))] = np.fromiter(
            young.keys(), dtype=np.int64, count=len(young))
        return out[1:]

    def nbytes(self) -> int:
        """Memory held: the dict, its keys' and rows' int objects, and the sorted arrays."""
        young = self.young
        ints = len(young) * (sys.getsizeof(2**40) + sys.getsizeof(2**20))  # a key, a row
        return sys.getsizeof(young) + ints + self._old_keys.nbytes + self._old_rows.nbytes
