"""A practice session's learning curve as uPlot series, grown game by game (no viser here).

`SessionCurve` keeps one session's games as they finish (only the new rows are appended) and
gives the uPlot data of the Practice tab's live plot: each game's time with penalties, the
running average, the hole falls (on their own axis) and the teacher's mean as a flat line.
`overlay` puts several sessions' running averages on one x axis for Compare; shorter sessions
end in NaN, which uPlot neither draws nor uses for its ranges.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from labyrinth_core.experiments.compare import CompareConfig, running_mean
from labyrinth_core.sessions.store import GameRow

# The running average over as many games as the paper's comparison (experiments/compare.py) uses.
RUNNING_WINDOW: int = CompareConfig.model_fields["running_window"].default
# Colours of the overlaid sessions (cycled), distinct on the panel's light background.
PALETTE = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf", "#8c564b", "#e377c2")


class SessionCurve:
    """One session's games in order; `append` takes only rows not seen yet."""

    def __init__(self, sid: int, teacher_mean: float | None = None) -> None:
        self.sid = sid
        self.teacher_mean = teacher_mean
        self._times: list[float] = []
        self._falls: list[int] = []

    @property
    def games(self) -> int:
        return len(self._times)

    def append(self, rows: Sequence[GameRow]) -> int:
        """Add the rows that follow the ones already here (a row replayed after a resume is skipped);
        returns how many were added. A gap (a row for a game not next in line) raises ValueError."""
        added = 0
        for row in rows:
            if row.game < len(self._times):
                continue
            if row.game != len(self._times):
                raise ValueError(f"session {self.sid}: game {row.game} arrived before game {len(self._times)}")
            self._times.append(float(row.time))
            self._falls.append(int(row.hole_falls))
            added += 1
        return added

    def times(self) -> np.ndarray:
        return np.asarray(self._times, dtype=float)

    def average(self) -> np.ndarray:
        times = self.times()
        return running_mean(times, RUNNING_WINDOW) if len(times) else times

    def data(self) -> tuple[np.ndarray, ...]:
        """(game number from 1, time, running average, hole falls, teacher's mean) for `curve_series`."""
        n = len(self._times)
        teacher = np.nan if self.teacher_mean is None else float(self.teacher_mean)
        return (
            np.arange(1, n + 1, dtype=float),
            self.times(),
            self.average(),
            np.asarray(self._falls, dtype=float),
            np.full(n, teacher),
        )


def curve_series() -> tuple[dict[str, Any], ...]:
    """The uPlot series of `SessionCurve.data`: times as dots, the average and the teacher as lines."""
    return (
        {"label": "game"},
        {"label": "game time (s)", "stroke": "#495057", "width": 0, "points": {"show": True, "size": 6}},
        {"label": f"average of {RUNNING_WINDOW}", "stroke": PALETTE[0], "width": 2},
        {"label": "hole falls", "scale": "falls", "stroke": "#e8590c", "width": 1, "points": {"show": True, "size": 3}},
        {"label": "teacher", "stroke": "#2b8a3e", "width": 1.5, "dash": (6.0, 4.0)},
    )


def curve_axes() -> tuple[dict[str, Any], ...]:
    return (
        {"label": "game"},
        {"label": "time (s)"},
        {"scale": "falls", "side": 1, "label": "falls", "grid": {"show": False}},
    )


# The falls axis starts at 0 and shows at least 0..3 (uPlot's own range for all-zero data is 0..100).
CURVE_SCALES: dict[str, Any] = {
    "x": {"time": False},
    "falls": {"range": {"min": {"pad": 0, "soft": 0, "mode": 1}, "max": {"pad": 0.1, "soft": 3, "mode": 1}}},
}


def overlay(curves: Sequence[SessionCurve]) -> tuple[np.ndarray, ...]:
    """(game number, each curve's running average, NaN past its last game) on one x axis."""
    n = max((c.games for c in curves), default=0)
    columns = []
    for c in curves:
        column = np.full(n, np.nan)
        column[: c.games] = c.average()
        columns.append(column)
    return (np.arange(1, n + 1, dtype=float), *columns)


def overlay_series(labels: Sequence[str]) -> tuple[dict[str, Any], ...]:
    return (
        {"label": "game"},
        *({"label": label, "stroke": PALETTE[i % len(PALETTE)], "width": 2} for i, label in enumerate(labels)),
    )
