"""The direct learner's cell index (young cells in a dict, old ones in sorted arrays) answers as a
dict would, across its merges, and holds far fewer bytes per cell than a dict."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from labyrinth_core.learning.direct import cellindex
from labyrinth_core.learning.direct.cellindex import CellIndex


def test_the_index_answers_as_a_dict_across_merges(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(cellindex, "YOUNG_MIN", 50)  # many merges in a small test
    rng = np.random.default_rng(0)
    index, reference = CellIndex(), {}
    universe = rng.choice(10**11, size=6000, replace=False)
    merges = 0
    for start in range(0, 5000, 37):
        new = universe[start : start + 37].tolist()
        young_before = len(index.young)
        index.add(new, list(range(len(reference) + 1, len(reference) + 1 + len(new))))
        reference.update(zip(new, range(len(reference) + 1, len(reference) + 1 + len(new))))
        merges += len(index.young) < young_before + len(new)
        probe = rng.choice(universe, size=30)  # some present, some not
        expected = [reference.get(k, 0) for k in probe.tolist()]
        assert index.rows_of(probe).tolist() == expected
        assert [index.get(k) for k in probe[:5].tolist()] == expected[:5]
    assert merges > 10 and len(index) == len(reference)
    assert index.rows_of(np.array([0, 2**62], dtype=np.int64)).tolist() == [0, 0]
    assert index.keys_by_row().tolist() == list(reference)  # rows 1, 2, ... in order


def test_a_loaded_index_gives_the_rows_in_order_and_refuses_a_second_load() -> None:
    keys = np.array([50, 7, 1_000_000_007, 3], dtype=np.int64)
    index = CellIndex()
    index.load(keys)
    assert index.rows_of(keys).tolist() == [1, 2, 3, 4] and index.get(8) == 0
    assert index.keys_by_row().tolist() == keys.tolist()
    index.add([9], [5])
    assert index.keys_by_row().tolist() == [*keys.tolist(), 9]
    with pytest.raises(ValueError, match="already"):
        index.load(keys)


def test_old_cells_cost_a_small_part_of_a_dict_entry() -> None:
    n = 200_000
    index = CellIndex()
    keys = np.arange(n, dtype=np.int64) * 7919 + 2**33
    index.add(keys.tolist(), list(range(1, n + 1)))
    as_dict = sys.getsizeof(dict(zip(keys.tolist(), range(n)))) / n + 32 + 28  # slot, key int, row int
    assert index.nbytes() / n < 0.3 * as_dict
