"""Pace a game on the wall clock: how many control steps are due now, with stalls skipped."""

from __future__ import annotations

# A long stall (a suspended laptop, a busy machine) is skipped rather than replayed at once.
MAX_CATCH_UP_STEPS = 6


class WallClockPacer:
    """The steps a game owes the wall clock since an anchor (a start, a resume, a speed change).

    The game should have played `speed` x the wall time since the anchor. A backlog beyond
    `MAX_CATCH_UP_STEPS * speed` steps is a stall: only that many are due and the anchor moves
    on, so the game skips the stall instead of racing through it.
    """

    def __init__(self) -> None:
        self.time: float | None = None  # None: not anchored (not started)
        self.steps = 0

    def anchor(self, now: float, steps: int) -> None:
        self.time = now
        self.steps = steps

    def clear(self) -> None:
        self.time = None
        self.steps = 0

    def behind(self, now: float, steps: int, dt: float, speed: float = 1.0) -> int:
        """Steps the game is behind the clock, uncapped (0 when not anchored)."""
        if self.time is None:
            return 0
        return max(0, self.steps + int((now - self.time) * speed / dt) - steps)

    def due(self, now: float, steps: int, dt: float, speed: float = 1.0) -> int:
        """Steps to run now: the backlog, capped (a stall moves the anchor)."""
        due = self.behind(now, steps, dt, speed)
        most = int(MAX_CATCH_UP_STEPS * speed)
        if due > most:
            due = most
            self.anchor(now, steps + due)
        return due
