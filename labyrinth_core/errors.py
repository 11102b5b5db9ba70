"""Errors a user can cause and fix. The CLI prints these as one line, never a traceback."""

from __future__ import annotations


class LabyrinthError(Exception):
    """Base class for every error that is the user's to fix (bad file, bad option)."""


class MazeError(LabyrinthError):
    """A maze file or maze name that cannot be used."""


class GameFileError(LabyrinthError):
    """A game (demonstration) file that cannot be read or does not fit the maze."""


class GameFileExistsError(GameFileError):
    """A game file would replace one that exists (the store then takes the next free id)."""


class PolicyError(LabyrinthError):
    """A policy specification that cannot be parsed."""


class Terminated(KeyboardInterrupt):
    """SIGTERM (kill, a batch scheduler, a container stop), raised by the command line where Ctrl-C's
    KeyboardInterrupt would be, so that every clean-up written for Ctrl-C runs for it too. (Without
    it Python dies at once, with no clean-up: an experiment's worker processes are left behind, and
    a practice session is not marked paused.) Not a user's error: it lives here, at the bottom of
    the layers, so that the library can tell the two interruptions apart."""


def interruption_reason(exc: KeyboardInterrupt) -> str:
    """What a paused session or a log says stopped it."""
    return "terminated (SIGTERM)" if isinstance(exc, Terminated) else "interrupted (Ctrl-C)"


def one_line(exc: BaseException | str) -> str:
    """An error's text on one line: every message the library raises is one line, and some causes are not."""
    text = " ".join(str(exc).split())
    return text or (type(exc).__name__ if isinstance(exc, BaseException) else "")
