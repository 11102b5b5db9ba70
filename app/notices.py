"""A game's notices (`labyrinth_core.sim.notices`) as the tab's notifications, marked on the board."""

from __future__ import annotations

import viser

from app.board.view import BoardView
from labyrinth_core.sim.notices import Notice

COLOURS = {"hole": "red", "reset": "orange", "goal": "green", "gave_up": "gray", "failed": "red"}
PLAYER_TITLES = {"hole": "Hole", "reset": "No progress", "goal": "Goal!", "gave_up": "Time is up"}
AGENT_TITLES = {
    "hole": "Agent: hole",
    "reset": "Agent: no progress",
    "goal": "Agent: goal!",
    "gave_up": "Agent: time is up",
    "failed": "Agent stopped",
}
PENALTIES = ("hole", "reset")  # told briefly and marked where they happened


def tell(client: viser.ClientHandle, view: BoardView, notice: Notice, titles: dict[str, str]) -> None:
    """Show `notice` in the tab, titled from `titles` (PLAYER_TITLES or AGENT_TITLES)."""
    if notice.where is not None and notice.kind in PENALTIES:
        view.mark(notice.kind, notice.where)
    auto = 3.0 if notice.kind in PENALTIES else 8.0
    text = f"{notice.message} (clock {notice.clock:.1f} s)"
    client.add_notification(titles[notice.kind], text, auto_close_seconds=auto, color=COLOURS[notice.kind])
