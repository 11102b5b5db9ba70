"""The Practice tab's learner menu is the learner registry's."""

from __future__ import annotations

from app.sessions import SessionHub
from labyrinth_core.learning.registry import PRACTICE_LEARNERS
from tests.app.test_practice_feature import make_feature


def test_the_practice_tabs_learner_menu_lists_the_registrys_learners(server, tmp_path):
    hub = SessionHub(tmp_path / "sessions.sqlite")
    feature, _ = make_feature(server, hub, tmp_path / "demos")
    assert tuple(feature.panel.learner.options) == PRACTICE_LEARNERS
