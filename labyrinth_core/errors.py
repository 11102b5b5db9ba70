"""Errors a user can cause and fix. The CLI prints these as one line, never a traceback."""

from __future__ import annotations


class LabyrinthError(Exception):
    """Base class for every error that is the user's to fix (bad file, bad option)."""


class MazeError(LabyrinthError):
    """A maze file or maze name that cannot be used."""


class GameFileError(LabyrinthError):
    """A game (demonstration) file that cannot be read or does not fit the maze."""


class PolicyError(LabyrinthError):
    """A policy specification that cannot be parsed."""
