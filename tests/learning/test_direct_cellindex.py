"""The direct learner's cell index (an open-addressing hash table in numpy arrays) answers as a dict
would, across its growths, and holds far fewer bytes per cell than a dict."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from labyrinth_core.learning.direct import cellindex
from labyrinth_core.learning.direct.cellindex import MAX_LOAD, CellIndex


def test_the_index_answers_as_a_dict_across_growths(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(cellindex, "MIN_SLOTS", 8)  # many growths in a small test
    rng = np.random.default_rng(0)
    index, reference = CellIndex(), {}
    universe = rng.choice(10**11, size=6000, replace=False)
    sizes = set()
    for start in range(0, 5000, 37):
        new = universe[start : start + 37].tolist()
        rows = index.add(new).tolist()
        assert rows == list(range(len(reference) + 1, len(reference) + 1 + len(new)))
        reference.update(zip(new, rows))
        sizes.add(len(index.slots))
        assert len(index) <= MAX_LOAD * len(index.slots)
        probe = rng.choice(universe, size=30)  # some present, some not
        expected = [reference.get(k, 0) for k in probe.tolist()]
        assert index.rows_of(probe).tolist() == expected
        assert [index.get(k) for k in probe[:5].tolist()] == expected[:5]
    assert len(sizes) >= 7 and len(index) == len(reference)
    assert index.rows_of(np.array([0, 2**62], dtype=np.int64)).tolist() == [0, 0]
    assert index.keys_by_row().tolist() == list(reference)  # rows 1, 2, ... in order


def test_keys_of_one_home_slot_probe_on_and_wrap_around(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(cellindex, "MIN_SLOTS", 16)
    index = CellIndex()
    # Keys whose hash lands in the last slot, so that probing wraps to slot 0.
    homes = {k: cellindex._home(k, 15) for k in range(4000)}
    last = [k for k, h in homes.items() if h == 15][:5]
    assert len(last) == 5
    assert index.add(last).tolist() == [1, 2, 3, 4, 5] and len(index.slots) == 16
    assert index.rows_of(np.array(last + [k for k, h in homes.items() if h == 15][5:7])).tolist() == [
        1,
        2,
        3,
        4,
        5,
        0,
        0,
    ]
    assert np.count_nonzero(index.slots[:4]) == 4  # the wrapped ones


def test_a_loaded_index_gives_the_rows_in_order_and_refuses_a_second_load() -> None:
    keys = np.array([50, 7, 1_000_000_007, 3], dtype=np.int64)
    index = CellIndex()
    index.load(keys)
    assert index.rows_of(keys).tolist() == [1, 2, 3, 4] and index.get(8) == 0
    assert index.keys_by_row().tolist() == keys.tolist()
    assert index.add([9]).tolist() == [5]
    assert index.keys_by_row().tolist() == [*keys.tolist(), 9]
    with pytest.raises(ValueError, match="already"):
        index.load(keys)
    with pytest.raises(ValueError, match="at least 0"):
        index.add([-1])


def test_cells_cost_a_small_part_of_a_dict_entry() -> None:
    n = 200_000
    index = CellIndex()
    keys = np.arange(n, dtype=np.int64) * 7919 + 2**33
    index.add(keys)
    as_dict = sys.getsizeof(dict(zip(keys.tolist(), range(n)))) / n + 32 + 28  # slot, key int, row int
    assert index.nbytes() / n < 0.3 * as_dict
    assert index.nbytes() / n <= 8 + 4 / (MAX_LOAD / 2) + 1  # a key, and slots at least half as full as allowed
