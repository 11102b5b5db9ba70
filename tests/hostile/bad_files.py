"""Building hostile files at test time: game files with one fault, FIFOs, device nodes.

Nothing here is shipped as a file; every bad input is made inside the test's tmp_path.
"""

from __future__ import annotations

import io
import json
import os
import threading
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

DEEP_JSON = "[" * 100_000 + "]" * 100_000
LONG_NUMBER = "1" * 5001  # over Python's 4,300-digit limit for int()


def npy_bytes(array: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.save(buf, array, allow_pickle=False)
    return buf.getvalue()


def write_game(
    path: Path, arrays: dict[str, np.ndarray], meta: dict | str | bytes, extra: list[tuple[str, bytes]] = ()
) -> Path:
    """A game file as a zip of .npy members, written without save_game's checks; `extra`
    members are appended as given (a second member of the same name makes the zip ambiguous)."""
    blob = meta if isinstance(meta, bytes) else (meta if isinstance(meta, str) else json.dumps(meta)).encode()
    members = [(f"{k}.npy", npy_bytes(v)) for k, v in arrays.items()]
    members.append(("meta.npy", npy_bytes(np.frombuffer(blob, dtype=np.uint8))))
    with zipfile.ZipFile(path, "w") as zf:
        for name, data in [*members, *extra]:
            zf.writestr(name, data)
    return path


def json_with(data: dict, keys: tuple[str, ...], literal: str) -> str:
    """`data` as JSON with the value at `keys` written as the raw `literal` (NaN, a 5,001-digit number...)."""
    marker = "__literal__"
    copy = json.loads(json.dumps(data))
    inner = copy
    for k in keys[:-1]:
        inner = inner[k]
    inner[keys[-1]] = marker
    return json.dumps(copy).replace(f'"{marker}"', literal)


def with_result(meta: dict, **result: Any) -> dict:
    return {**meta, "result": {**meta["result"], **result}}


def make_fifo(path: Path) -> Path:
    os.mkfifo(path)
    return path


def make_char_device(path: Path, major: int, minor: int) -> Path:
    """A character device node in the test's folder (1, 7 is /dev/full; 1, 5 is /dev/zero)."""
    try:
        os.mknod(path, 0o666 | 0o020000, os.makedev(major, minor))  # S_IFCHR
    except PermissionError:
        pytest.skip("making a device node needs root")
    return path


def returns_within(seconds: float, fn: Callable[[], Any], fifos: tuple[Path, ...] = ()) -> Any:
    """fn()'s result (or exception), failing the test if it has not returned within `seconds`.

    A reader stuck on a FIFO is released afterwards (a writer opens and closes it), so a
    failing test does not leave a thread blocked forever."""
    out: dict[str, Any] = {}

    def run() -> None:
        try:
            out["value"] = fn()
        except BaseException as exc:  # noqa: BLE001 - handed to the test
            out["error"] = exc

    worker = threading.Thread(target=run, daemon=True)
    worker.start()
    worker.join(seconds)
    stuck = worker.is_alive()
    for fifo in fifos:
        if stuck:
            try:
                os.close(os.open(fifo, os.O_WRONLY | os.O_NONBLOCK))
            except OSError:
                pass
    worker.join(5)
    assert not stuck, f"still running after {seconds} s (blocked on a FIFO?)"
    if "error" in out:
        raise out["error"]
    return out.get("value")


def one_line(text: str) -> str:
    assert "\n" not in text, text
    assert "Traceback" not in text, text
    return text
