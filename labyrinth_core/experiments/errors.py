"""The experiments' one error: a setting, a results folder or an executor the user got wrong.

Its own module so that the trials and the executors that run them can both raise it without
importing each other."""

from __future__ import annotations

from ..errors import LabyrinthError


class ExperimentError(LabyrinthError):
    pass
