"""The error of practice that cannot go on: its own module, so that the learner and its Q functions
(q_lwpr raises it when a model diverges) both import it without importing each other."""

from __future__ import annotations

from ...errors import LabyrinthError


class PracticeError(LabyrinthError):
    """Practice that cannot go on (a Q value that is no longer a number, a missing representation)."""
