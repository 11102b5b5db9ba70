"""Settings added since a config was stored: old configs read as what they were, new ones fingerprint alike."""

from __future__ import annotations

from labyrinth_core.settings_history import drop_before, fill_before

BEFORE = {("learner", "segmenter", "corner_hold"): "level", ("direct", "reset_reward"): None}


def test_a_stored_config_without_a_setting_gets_its_value_before() -> None:
    stored = {"learner": {"segmenter": {"level_tilt": 0.02}}, "direct": {"alpha": 0.2, "reset_reward": -5.0}}
    assert fill_before(stored, BEFORE) == {
        "learner": {"segmenter": {"level_tilt": 0.02, "corner_hold": "level"}},
        "direct": {"alpha": 0.2, "reset_reward": -5.0},
    }  # one it has is kept
    # a section it lacks, or data that is not a config at all, is left for validation to refuse
    assert fill_before({"learner": 3}, BEFORE) == {"learner": 3}
    assert fill_before([1, 2], BEFORE) == [1, 2]


def test_a_setting_at_its_value_before_leaves_the_fingerprint_as_it_was() -> None:
    now = {"learner": {"segmenter": {"corner_hold": "level", "level_tilt": 0.02}}, "direct": {"reset_reward": None}}
    assert drop_before(now, BEFORE) == {"learner": {"segmenter": {"level_tilt": 0.02}}, "direct": {}}
    other = {"learner": {"segmenter": {"corner_hold": "into_walls"}}, "direct": {"reset_reward": -1000.0}}
    assert drop_before(other, BEFORE) == other  # another value is another experiment
