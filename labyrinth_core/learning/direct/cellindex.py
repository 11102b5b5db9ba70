"""Cell keys to rows of the Q array, for tens of millions of cells: an open-addressing hash table in
numpy arrays, probed by numba-compiled code.

`keys[r]` is the key of row r (rows 1, 2, ... in creation order; `keys[0]` is unused), and
`slots` (a power of two of them, int32) hold rows: 0 is an empty slot. A key's home slot is
bits 32 and up of its Fibonacci hash (key × 2⁶⁴/φ mod 2⁶⁴); a lookup walks from there to the
first slot that is empty (absent) or whose row has the key (linear probing). The table doubles,
re-inserting the rows in order, before its load would pass `MAX_LOAD`, so a probe meets on
average fewer than ≈ 2.5 slots. A cell costs its key (8 bytes) and 4 / load bytes of slots:
16-24 bytes, against ≈ 100 for a Python dict entry.

The kernels (`find`, `insert`) are called from the learner's own kernels (`lockstep`,
`observed`), with the arrays; callers `reserve` room first, so that no kernel ever grows them.
"""

from __future__ import annotations

import numba
import numpy as np

MAX_LOAD = 0.5  # cells per slot at most
MIN_SLOTS = 1 << 10
_GOLDEN = np.uint64(0x9E3779B97F4A7C15)  # 2**64 / golden ratio, odd


@numba.njit(cache=True, nogil=True)
def _home(key: int, mask: int) -> int:
    """Bits 32 and up of the product, as many as the mask has (tables of up to 2**32 slots)."""
    return int((np.uint64(key) * _GOLDEN) >> np.uint64(32)) & mask


@numba.njit(cache=True, nogil=True)
def find(slots: np.ndarray, keys: np.ndarray, key: int) -> int:
    """The row of `key`, 0 if absent."""
    mask = len(slots) - 1
    i = _home(key, mask)
    while True:
        r = slots[i]
        if r == 0 or keys[r] == key:
            return r
        i = (i + 1) & mask


@numba.njit(cache=True, nogil=True)
def insert(slots: np.ndarray, keys: np.ndarray, count: np.ndarray, key: int) -> int:
    """A new row for `key` (absent): row count[0] + 1, counted in `count`. Room must be reserved."""
    mask = len(slots) - 1
    i = _home(key, mask)
    while slots[i] != 0:
        i = (i + 1) & mask
    r = count[0] + 1
    count[0] = r
    keys[r] = key
    slots[i] = r
    return r


@numba.njit(cache=True, nogil=True)
def _rehash(slots: np.ndarray, keys: np.ndarray, n: int) -> None:
    mask = len(slots) - 1
    for r in range(1, n + 1):
        i = _home(keys[r], mask)
        while slots[i] != 0:
            i = (i + 1) & mask
        slots[i] = r


@numba.njit(cache=True, nogil=True)
def _find_many(slots: np.ndarray, keys: np.ndarray, queries: np.ndarray, out: np.ndarray) -> None:
    for b in range(len(queries)):
        out[b] = find(slots, keys, queries[b])


@numba.njit(cache=True, nogil=True)
def _insert_many(slots: np.ndarray, keys: np.ndarray, count: np.ndarray, new: np.ndarray, out: np.ndarray) -> None:
    for b in range(len(new)):
        out[b] = insert(slots, keys, count, new[b])


class CellIndex:
    """Distinct int keys (≥ 0) to rows 1, 2, ... in the order added (0: not in the index)."""

    def __init__(self) -> None:
        self.slots = np.zeros(MIN_SLOTS, dtype=np.int32)
        self.keys = np.full(MIN_SLOTS // 2 + 1, -1, dtype=np.int64)  # by row; row 0 is no cell
        self.count = np.zeros(1, dtype=np.int64)  # rows in use (an array: the kernels update it)

    def __len__(self) -> int:
        return int(self.count[0])

    def reserve(self, n: int) -> bool:
        """Room for `n` more keys without growing; whether the arrays were replaced."""
        need = int(self.count[0]) + n
        grown = False
        if need + 1 > len(self.keys):  # grown by a quarter (at least to the need): a copy per key every few growths
            old, size = len(self.keys), max(need + 1, len(self.keys) + len(self.keys) // 4)
            try:  # in place (realloc), unless something else holds the array or a view of it
                self.keys.resize(size, refcheck=True)
                self.keys[old:] = -1
            except ValueError:
                keys = np.full(size, -1, dtype=np.int64)
                keys[:old] = self.keys
                self.keys = keys
            grown = True
        if need > MAX_LOAD * len(self.slots):
            size = len(self.slots)
            while need > MAX_LOAD * size:
                size *= 2
            self.slots = np.zeros(size, dtype=np.int32)
            _rehash(self.slots, self.keys, int(self.count[0]))
            grown = True
        return grown

    def get(self, key: int) -> int:
        """The row of one key, 0 if absent."""
        return int(find(self.slots, self.keys, key))

    def rows_of(self, keys: np.ndarray) -> np.ndarray:
        """The rows of B keys (int64), 0 for those absent, as intp."""
        out = np.empty(len(keys), dtype=np.intp)
        _find_many(self.slots, self.keys, np.ascontiguousarray(keys, dtype=np.int64), out)
        return out

    def add(self, keys: list[int] | np.ndarray) -> np.ndarray:
        """Keys not in the index yet, distinct: their new rows (intp), in order."""
        new = np.asarray(keys, dtype=np.int64).reshape(-1)
        if len(new) and new.min() < 0:
            raise ValueError("keys must be at least 0")
        self.reserve(len(new))
        out = np.empty(len(new), dtype=np.intp)
        _insert_many(self.slots, self.keys, self.count, new, out)
        return out

    def load(self, keys: np.ndarray) -> None:
        """An empty index takes these distinct keys as rows 1, 2, ... in order."""
        if len(self):
            raise ValueError("the index already has keys")
        self.add(keys)

    def keys_by_row(self) -> np.ndarray:
        """The keys of rows 1, 2, ..., n, in that order (a view: valid until the index changes)."""
        return self.keys[1 : len(self) + 1]

    def nbytes(self) -> int:
        """Memory the cells use: their keys and the slots (the keys array's unused room aside)."""
        return (len(self) + 1) * self.keys.itemsize + self.slots.nbytes
