"""SessionConfig: one of demos / demo_ids, the practice learner derived from q and learner, a JSON round trip."""

from __future__ import annotations

import pytest
from pydantic import ValidationError

from labyrinth_core.learning.config import LearnerConfig
from labyrinth_core.learning.practice.config import PracticeLearnerConfig, RewardConfig
from labyrinth_core.sessions.config import SessionConfig, SessionConfigError, session_config


def test_defaults_pick_five_demonstrations_at_random():
    cfg = SessionConfig()
    assert (cfg.demos, cfg.demo_ids, cfg.learner, cfg.q, cfg.games) == (5, None, "primitives", "tables", 300)
    assert cfg.observation == LearnerConfig(failure_scale=None)
    assert cfg.is_primitive


def test_demo_ids_alone_replace_the_default_k():
    cfg = SessionConfig(demo_ids=["teacher-0001", "teacher-0002"])
    assert cfg.demos is None and cfg.demo_ids == ["teacher-0001", "teacher-0002"]


@pytest.mark.parametrize("fields", [{"demo_ids": []}, {"demos": 0}, {"demos": None}, {"demos": None, "demo_ids": None}])
def test_no_demonstrations_is_refused(fields):
    with pytest.raises(ValidationError, match="no demonstrations"):
        SessionConfig(**fields)


def test_both_demos_and_ids_are_refused():
    with pytest.raises(ValidationError, match="not both"):
        SessionConfig(demos=3, demo_ids=["a"])


@pytest.mark.parametrize("learner", ["direct", "direct-observed"])
def test_direct_learners_refuse_lwpr(learner):
    with pytest.raises(ValidationError, match="tabular"):
        SessionConfig(learner=learner, q="lwpr")
    assert not SessionConfig(learner=learner).is_primitive


@pytest.mark.parametrize(
    "learner,q,kind",
    [
        ("primitives", "tables", "paper"),
        ("primitives", "lwpr", "paper"),
        ("primitives2", "tables", "direct"),
        ("primitives2", "lwpr", "direct"),
        ("direct", "tables", "paper"),
    ],
)
def test_practice_follows_q_and_learner(learner, q, kind):
    # A practice config that says otherwise is overruled: the session's own fields are the truth.
    given = PracticeLearnerConfig(
        q="lwpr" if q == "tables" else "tables",
        beta=1234.0,
        reward=RewardConfig(kind="direct" if kind == "paper" else "paper"),
    )
    cfg = SessionConfig(learner=learner, q=q, practice=given)
    assert (cfg.practice.q, cfg.practice.reward.kind, cfg.practice.beta) == (q, kind, 1234.0)


def test_practice_as_a_dict_is_normalised_too():
    cfg = SessionConfig.model_validate({"q": "lwpr", "practice": {"alpha": 0.25, "reward": {"no_progress_cm": 1.0}}})
    assert (cfg.practice.q, cfg.practice.alpha, cfg.practice.reward.no_progress_cm) == ("lwpr", 0.25, 1.0)


@pytest.mark.parametrize(
    "cfg",
    [
        SessionConfig(),
        SessionConfig(
            maze="/tmp/my maze.json",
            learner="primitives2",
            q="lwpr",
            demos=2,
            games=7,
            seed=3,
            demos_dir="d",
            player="teacher",
            checkpoint_every=2,
            max_game_seconds=60.5,
            observation=LearnerConfig(failure_scale=4.0, command_noise=0.0),
        ),
        SessionConfig(learner="direct-observed", demo_ids=["x-1", "ü-2"]),
    ],
)
def test_json_round_trip_is_exact(cfg):
    back = SessionConfig.model_validate_json(cfg.model_dump_json())
    assert back == cfg
    assert back.model_dump_json() == cfg.model_dump_json()


@pytest.mark.parametrize(
    "fields,match",
    [
        ({"learner": "sarsa"}, "learner"),
        ({"q": "nets"}, "q"),
        ({"games": 0}, "games"),
        ({"seed": -1}, "seed"),
        ({"max_game_seconds": float("nan")}, "max_game_seconds"),
        ({"colour": "red"}, "colour"),
        ({"practice": {"alpha": 5}}, "practice.alpha"),
        ({"maze": ""}, "maze"),
        ({"demo_ids": ["a", "b", "a"]}, "demo_ids: demonstration 'a' is listed twice"),
        ({"demo_ids": ["a", ""]}, "demo_ids: a demonstration id is empty"),
    ],
)
def test_bad_fields_are_refused_in_one_line(fields, match):
    with pytest.raises(SessionConfigError, match=match) as info:
        session_config(**fields)
    assert "\n" not in str(info.value)
    assert str(info.value).startswith("session settings: ")


def test_frozen():
    with pytest.raises(ValidationError):
        SessionConfig().games = 3  # type: ignore[misc]
