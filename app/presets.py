"""The learner settings preset as the Watch and Practice panels offer it: a dropdown of the library's
presets (`labyrinth_core.learning.presets.PRESETS`) with a one-line hint of what each one is.
"""

from __future__ import annotations

import viser

from labyrinth_core.learning.presets import DEFAULT_PRESET, PRESETS

PRESET_HINT = (
    "paper: the paper's method, every departure from it switched off; "
    "default: this code's choices, which add measured departures (not the paper's method)"
)


def add_preset_dropdown(gui: viser.GuiApi) -> viser.GuiDropdownHandle:
    """A 'Preset' dropdown of every preset, the default chosen."""
    return gui.add_dropdown("Preset", PRESETS, initial_value=DEFAULT_PRESET, hint=PRESET_HINT)


def preset_note(name: str) -> str:
    """' · paper preset' after a label when the preset is not the default, '' for the default (plain text)."""
    return "" if name == DEFAULT_PRESET else f" · {name} preset"
