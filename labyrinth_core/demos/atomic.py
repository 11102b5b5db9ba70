"""Atomic file writes: a crash, a full disk or Ctrl-C never leaves half a file under the final name.

Data goes to a temporary file beside the target, is flushed and fsynced, then renamed over
the target (or hard-linked, when an existing file must not be replaced).
"""

from __future__ import annotations

import errno
import os
import stat
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import BinaryIO

from ..files import not_regular_reason


def _read_umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


# Read once: os.umask is process-wide, so toggling it per write would race with other threads.
_UMASK = _read_umask()


def fsync_dir(folder: Path) -> None:
    """Make a rename durable (best effort: not every file system allows it)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def refuse_non_regular_target(path: Path) -> None:
    """OSError if `path` exists and is not a regular file (links followed).

    Renaming over a device, a FIFO or a folder would replace it (as root, `/dev/full` became
    a file); and the temporary file would be made beside it, in `/dev`.
    """
    try:
        mode = os.stat(path).st_mode
    except (FileNotFoundError, NotADirectoryError):  # nothing there (or a dangling link): a new file
        return
    if stat.S_ISDIR(mode):  # what os.replace would say, said before a temporary file is made
        raise IsADirectoryError(errno.EISDIR, os.strerror(errno.EISDIR), str(path))
    kind = not_regular_reason(mode)
    if kind is not None:
        raise OSError(errno.EINVAL, f"it is {kind}, not a regular file", str(path))


@contextmanager
def atomic_output(path: str | Path, overwrite: bool = True) -> Iterator[BinaryIO]:
    """Write `path` through the yielded binary file; it appears only if the block succeeds.

    With `overwrite=False` an existing file is never replaced, even by a racing writer
    (raises FileExistsError). A target that exists and is not a regular file is refused
    (OSError). Other failures raise OSError; the temporary file is removed.
    """
    path = Path(path)
    refuse_non_regular_target(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except FileExistsError:  # a folder on the way is a file; callers read FileExistsError as "target exists"
        raise NotADirectoryError(errno.ENOTDIR, "a folder on the path is a file", str(path.parent)) from None
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        os.fchmod(fd, 0o666 & ~_UMASK)  # mkstemp makes 0600; these are ordinary files
        with os.fdopen(fd, "wb") as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        if overwrite:
            refuse_non_regular_target(path)  # again: something may have appeared while writing
            os.replace(tmp, path)
        else:
            try:
                os.link(tmp, path)  # fails if the name exists: no window for a racing writer
            finally:
                Path(tmp).unlink(missing_ok=True)
        fsync_dir(path.parent)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_bytes(path: str | Path, data: bytes, overwrite: bool = True) -> Path:
    with atomic_output(path, overwrite) as fh:
        fh.write(data)
    return Path(path)


def atomic_write_text(path: str | Path, text: str, overwrite: bool = True) -> Path:
    return atomic_write_bytes(path, text.encode("utf-8"), overwrite)
