"""Reading a file a user (or an attacker) points at: regular files only, never more than a limit.

A FIFO named like a game file would block a reader forever, and a link to `/dev/zero` would
fill memory; both are refused before anything is read. Every failure is raised as the
caller's own error type, in one line that names the file and, for size, the limit.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from .errors import LabyrinthError

_KINDS = {
    stat.S_IFDIR: "a folder",
    stat.S_IFIFO: "a FIFO (named pipe)",
    stat.S_IFCHR: "a character device",
    stat.S_IFBLK: "a block device",
    stat.S_IFSOCK: "a socket",
}


def describe_size(n: int) -> str:
    """`256 MiB`, `1 MiB`, `512 KiB`, `300 bytes`: limits as people read them."""
    for unit, shift in (("GiB", 30), ("MiB", 20), ("KiB", 10)):
        if n >= 1 << shift and n % (1 << shift) == 0:
            return f"{n >> shift} {unit}"
    return f"{n} bytes"


def not_regular_reason(mode: int) -> str | None:
    """None for a regular file, else what the file is ('a FIFO (named pipe)', ...)."""
    if stat.S_ISREG(mode):
        return None
    return _KINDS.get(stat.S_IFMT(mode), "not a regular file")


def read_regular_file(path: str | Path, limit: int, what: str, error: type[LabyrinthError]) -> bytes:
    """The bytes of `path`, a regular file (links followed) of at most `limit` bytes.

    `what` names the kind of file in messages ("game file", "maze file"); `error` is the
    type raised for every failure (missing, a folder, a FIFO or device, too large, unreadable).
    """
    path = Path(path)

    def check(info: os.stat_result) -> None:
        kind = not_regular_reason(info.st_mode)
        if kind is not None:
            raise error(f"{path} is {kind}, not a {what}")
        if info.st_size > limit:
            raise error(f"{path}: {info.st_size} bytes, over the {describe_size(limit)} limit for a {what}")

    try:
        check(os.stat(path))
        # O_NONBLOCK: if a FIFO replaced the file since the check, opening it must not wait for a writer.
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
        with os.fdopen(fd, "rb") as fh:
            check(os.fstat(fh.fileno()))  # the file opened, which is what will be read
            data = fh.read(limit + 1)  # a file that grew since fstat is still cut at the limit
    except LabyrinthError:
        raise
    except FileNotFoundError:
        raise error(f"{path}: no such {what}") from None
    except OSError as exc:
        raise error(f"{path}: cannot read: {exc.strerror or exc}") from None
    if len(data) > limit:
        raise error(f"{path}: over the {describe_size(limit)} limit for a {what}")
    return data
