"""Small helpers for viser's GUI that every panel uses."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any


def from_user(fn: Callable[[Any], None]) -> Callable[[Any], None]:
    """Wrap an `on_update` callback so that values set from Python (which fire it too, with
    `event.client` None) do not echo back as the user's actions."""

    def cb(event: Any) -> None:
        if event.client is not None:
            fn(event)

    return cb


def speed_label(speed: float) -> str:
    """'2×' for 2.0: the speed menus' labels."""
    return f"{speed:g}×"


def parse_speed(label: str) -> float:
    return float(label.rstrip("×"))
