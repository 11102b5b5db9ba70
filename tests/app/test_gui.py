"""The GUI helpers every panel uses."""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

from app.gui import TwoWayInput


class FakeSlider:
    """What TwoWayInput uses of a viser input handle: `value` and `on_update`."""

    def __init__(self, value: float) -> None:
        self.value = value
        self.callbacks: list[Any] = []

    def on_update(self, cb: Any) -> None:
        self.callbacks.append(cb)

    def user_sets(self, value: float) -> None:
        """As viser does on a client's update: the value is stored at once ..."""
        self.value = value

    def run_callbacks(self) -> None:
        """... and the callbacks run later, on its thread pool."""
        for cb in self.callbacks:
            cb(SimpleNamespace(client=object(), target=self))


def test_show_puts_the_apps_state_in_the_input():
    slider, taken = FakeSlider(0.0), []
    box = TwoWayInput(slider, taken.append)
    box.show(1.5)
    box.show(2.0)
    assert slider.value == 2.0 and taken == []


def test_a_users_change_is_not_overwritten_before_its_callback_runs():
    slider, taken = FakeSlider(0.0), []
    box = TwoWayInput(slider, taken.append)
    box.show(0.3)
    slider.user_sets(0.5)
    box.show(0.3)  # the tab's loop shows the state from before the user's change
    assert slider.value == 0.5
    slider.run_callbacks()
    assert taken == [0.5]
    box.show(0.5)  # the app now shows the state the change led to, and later states again
    box.show(0.7)
    assert slider.value == 0.7 and taken == [0.5]


def test_values_set_from_python_do_not_echo_back_as_the_users():
    slider, taken = FakeSlider(0.0), []
    TwoWayInput(slider, taken.append)
    for cb in slider.callbacks:
        cb(SimpleNamespace(client=None, target=slider))  # viser fires callbacks for Python's own sets too
    assert taken == []


class FakeDropdown(FakeSlider):
    def __init__(self, value: str, options: tuple[str, ...]) -> None:
        super().__init__(value)  # type: ignore[arg-type]
        self._options = options

    @property
    def options(self) -> tuple[str, ...]:
        return self._options

    @options.setter
    def options(self, options: tuple[str, ...]) -> None:
        self._options = options
        if self.value not in options:  # as viser's dropdown does
            self.value = options[0]


def test_new_options_keep_a_users_pick_that_is_on_its_way():
    menu, taken = FakeDropdown("#1", ("#1",)), []
    box = TwoWayInput(menu, taken.append)
    box.set_options(("#2", "#1"))  # a new session appears; the app's pick stays
    menu.user_sets("#2")
    box.set_options(("#3", "#2", "#1"))
    box.show("#1")  # the app still shows its old pick
    menu.run_callbacks()
    assert taken == ["#2"]
    box.set_options(("#4",))  # the pick is gone: the menu moves to the first, and the app shows its own again
    box.show("#4")
    assert menu.value == "#4"
