"""Small helpers for viser's GUI that every panel uses."""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Generic, TypeVar

import viser

H = TypeVar("H")  # a GUI handle
T = TypeVar("T")  # an input's value


def from_user(fn: Callable[[viser.GuiEvent[H]], None]) -> Callable[[viser.GuiEvent[H]], None]:
    """Wrap an `on_update` callback so that values set from Python (which fire it too, with
    `event.client` None) do not echo back as the user's actions."""

    def cb(event: viser.GuiEvent[H]) -> None:
        if event.client is not None:
            fn(event)

    return cb


class TwoWayInput(Generic[T]):
    """A GUI input that both shows the app's state (`show`, from the tab's loop) and takes the
    user's changes (`on_user`, with the value the user set).

    viser stores a client's new value on the handle, then runs the callback later on a thread
    pool; a `show` in between would overwrite the user's value before the callback read it, and
    the change would be lost (on a busy machine, often). So `show` leaves the input alone while
    it holds a value the app did not put there: the user's change, waiting for its callback.
    """

    def __init__(self, handle: viser.GuiInputHandle[T], on_user: Callable[[T], None]) -> None:
        self.handle = handle
        self._on_user = on_user
        self._lock = threading.Lock()
        self._shown = handle.value  # the last value the app put in the input (or the user's, once taken)
        handle.on_update(from_user(self._changed))

    @property
    def value(self) -> T:
        return self.handle.value

    def show(self, value: T) -> None:
        with self._lock:
            if self.handle.value != self._shown:
                return  # the user's change is on its way to `on_user`: do not overwrite it
            self.handle.value = value
            self._shown = self.handle.value  # as viser stored it (cast to the input's type)

    def set_options(self, options: tuple[str, ...]) -> None:
        """A dropdown's new options (viser moves its value to the first when it is not among them)."""
        with self._lock:
            pending = self.handle.value != self._shown
            self.handle.options = options
            if not pending:
                self._shown = self.handle.value

    def _changed(self, event: viser.GuiEvent[viser.GuiInputHandle[T]]) -> None:
        with self._lock:
            value = self.handle.value
            self._shown = value
        self._on_user(value)


def speed_label(speed: float) -> str:
    """'2×' for 2.0: the speed menus' labels."""
    return f"{speed:g}×"


def parse_speed(label: str) -> float:
    return float(label.rstrip("×"))


MAX_K = 50  # demonstrations an agent may learn from when they are picked at random
MAX_SEED = 2**31 - 1


def whole_number(text: object, what: str, low: int, high: int) -> int:
    """A text box's whole number from `low` to `high`; ValueError naming `what` and the text otherwise.

    The Practice form takes its numbers in text boxes, not viser's number boxes: those clamp a value
    past their bounds and drop the characters they do not take ("1e12" becomes 112) without a word."""
    digits = str(text).strip().replace(",", "").replace("_", "")
    if not (digits.isascii() and digits.isdigit()) or len(digits) > 15:
        raise ValueError(f"{what} must be a whole number from {low:,} to {high:,} (got {str(text)[:40]!r})")
    number = int(digits)
    if not low <= number <= high:
        raise ValueError(f"{what} must be from {low:,} to {high:,} (got {number:,})")
    return number
