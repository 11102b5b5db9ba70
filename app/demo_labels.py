"""How the panels name a demonstration: its player, when it was played, and how it ended."""

from __future__ import annotations

from labyrinth_core.demos.gamefile import GameMeta
from labyrinth_core.demos.store import DemoEntry


def player_name(meta: GameMeta) -> str:
    """'Ada' for the player 'human:Ada' (the kind of player is left out)."""
    return meta.player.split(":", 1)[-1]


def played_at(entry: DemoEntry) -> str:
    """'2025-01-02 12:00': the minute the game was saved."""
    return entry.meta.created[:16].replace("T", " ")


def outcome(entry: DemoEntry) -> str:
    """'24.8 s' for a game that reached the goal, 'gave up 180 s' for one that did not."""
    r = entry.meta.result
    return f"{r.time:.1f} s" if r.completed else f"gave up {r.time:.0f} s"
