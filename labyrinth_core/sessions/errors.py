"""The sessions room's own error: kept apart so that the lock and the store share it without one importing the other."""

from __future__ import annotations

from ..errors import LabyrinthError


class SessionDatabaseError(LabyrinthError):
    """The sessions database cannot be used (corrupt, locked, newer, a folder), or a request it refuses."""
