"""The direct learner's one checkpoint format: the file compare writes is refused when it is not a
regular file (a FIFO must not hang the reader) or holds Python objects, without numpy's advice to
load it unsafely; a session's arrays are the same format, and a file is replaced atomically."""

from __future__ import annotations

import os
import threading
from pathlib import Path

import numpy as np
import pytest

from labyrinth_core.learning.direct.checkpoint import (
    CheckpointError,
    load_checkpoint,
    load_state,
    save_checkpoint,
    state_arrays,
)
from labyrinth_core.learning.direct.config import DirectQConfig
from labyrinth_core.learning.direct.lockstep import GameRecord, LearnerRun
from labyrinth_core.learning.direct.table import QTable

CFG = DirectQConfig()
N_CELLS = 1000


def _runs() -> tuple[list[LearnerRun], QTable]:
    runs = [
        LearnerRun((0, b), 5, [GameRecord(10.0 + b, True, 30, 1, 0), GameRecord(9.5, False, 28, 0, 2)]) for b in (0, 1)
    ]
    table = QTable(CFG, 2, N_CELLS)
    table.load(np.array([3, N_CELLS + 7], dtype=np.int64), np.arange(18, dtype=np.float64).reshape(2, 9))
    return runs, table


def test_a_file_and_a_sessions_arrays_are_one_format_that_loads_back_exactly(tmp_path: Path) -> None:
    runs, table = _runs()
    save_checkpoint(tmp_path / "c.npz", "abc", runs, table)
    with np.load(tmp_path / "c.npz", allow_pickle=False) as z:
        on_file = {k: z[k] for k in z.files}
    arrays = state_arrays(runs, table)
    assert on_file.keys() == {"fingerprint", *arrays} and "falls1" in arrays and "resets0" in arrays
    assert all(np.array_equal(on_file[k], v) for k, v in arrays.items())
    back, back_table = [LearnerRun((0, b), 5) for b in (0, 1)], QTable(CFG, 2, N_CELLS)
    load_checkpoint(tmp_path / "c.npz", "abc", back, back_table)
    assert [r.played for r in back] == [r.played for r in runs]
    assert all(np.array_equal(a, b) for a, b in zip(back_table.export(), table.export()))
    assert sorted(os.listdir(tmp_path)) == ["c.npz"]  # written through a temporary file, renamed into place
    save_checkpoint(tmp_path / "c.npz", "abc", back, back_table)
    assert sorted(os.listdir(tmp_path)) == ["c.npz"]


def test_games_without_falls_and_resets_are_kept_as_unknown() -> None:
    runs, table = _runs()
    runs[1].played.append(GameRecord(8.0, True, 25))  # recorded before falls were
    arrays = state_arrays(runs, table)
    assert "falls0" in arrays and "falls1" not in arrays
    back = [LearnerRun((0, b), 5) for b in (0, 1)]
    load_state(arrays, back, QTable(CFG, 2, N_CELLS))
    assert back[1].played[0].falls is None and back[0].played[0].falls == 1


def test_a_checkpoint_that_is_a_fifo_is_refused_at_once(tmp_path: Path) -> None:
    path = tmp_path / "c.npz"
    os.mkfifo(path)
    runs, table = [LearnerRun((0,), 5)], QTable(CFG, 1, N_CELLS)
    got: list[BaseException] = []

    def load() -> None:
        try:
            load_checkpoint(path, "abc", runs, table)
        except BaseException as exc:  # noqa: BLE001 - handed to the test's thread
            got.append(exc)

    reader = threading.Thread(target=load, daemon=True)
    reader.start()
    reader.join(10.0)
    assert not reader.is_alive(), "the reader waits on the FIFO"
    assert isinstance(got[0], CheckpointError) and "FIFO" in str(got[0])


def test_a_checkpoint_holding_python_objects_is_refused_without_unsafe_advice(tmp_path: Path) -> None:
    path = tmp_path / "c.npz"
    np.savez(path, fingerprint=np.array("abc"), keys=np.array([object()], dtype=object))
    with pytest.raises(CheckpointError, match="holds Python objects") as err:
        load_checkpoint(path, "abc", [LearnerRun((0,), 5)], QTable(CFG, 1, N_CELLS))
    assert "allow_pickle" not in str(err.value) and "\n" not in str(err.value)


@pytest.mark.parametrize(
    ("content", "reason"), [(b"not a zip", "cannot read the checkpoint"), (None, "has no array 'keys'")]
)
def test_a_damaged_checkpoint_is_told_in_one_line(tmp_path: Path, content: bytes | None, reason: str) -> None:
    path = tmp_path / "c.npz"
    if content is None:
        np.savez(path, fingerprint=np.array("abc"), time0=np.zeros(1), completed0=np.zeros(1, bool), steps0=np.zeros(1))
    else:
        path.write_bytes(content)
    with pytest.raises(CheckpointError, match=reason) as err:
        load_checkpoint(path, "abc", [LearnerRun((0,), 5)], QTable(CFG, 1, N_CELLS))
    assert "\n" not in str(err.value)
