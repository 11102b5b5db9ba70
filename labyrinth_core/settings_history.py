"""Settings added to a config after results were stored with it.

A stored config (a practice session's, an experiment folder's) says what made its results. When a
setting is added later, a config stored before it has no such key, and the code then behaved as one
value of it does: its value "before". A table of them, {path of keys: value before}, lets the code
read old configs as what they were (`fill_before`) and fingerprint new ones so that a config at
every value before matches the configs stored without those keys (`drop_before`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

SettingsBefore = Mapping[tuple[str, ...], Any]
"""(key, key, ..., setting) -> the value that behaves as the code did before the setting existed."""


def _parent(config: Any, path: tuple[str, ...]) -> dict | None:
    """The dict holding path's last key, or None where the config has no such section."""
    for key in path[:-1]:
        config = config.get(key) if isinstance(config, dict) else None
    return config if isinstance(config, dict) else None


def fill_before(stored: Any, before: SettingsBefore) -> Any:
    """`stored` (JSON data, changed in place) with each setting it lacks at its value before; a section it
    lacks, or anything that is not a dict, is left for validation to refuse."""
    for path, value in before.items():
        parent = _parent(stored, path)
        if parent is not None:
            parent.setdefault(path[-1], value)
    return stored


def drop_before(dumped: dict, before: SettingsBefore) -> dict:
    """`dumped` (a config's JSON data, changed in place) without the settings that are at their value before:
    what a config stored before they existed holds."""
    for path, value in before.items():
        parent = _parent(dumped, path)
        if parent is not None and path[-1] in parent and parent[path[-1]] == value:
            del parent[path[-1]]
    return dumped
