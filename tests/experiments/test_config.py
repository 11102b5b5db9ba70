"""The settings every experiment shares are one base config's, with one set of bounds, and moving
them there changed no fingerprint and no saved summary's config."""

from __future__ import annotations

import pytest
from pydantic import ValidationError

from labyrinth_core.cli.main import build_parser
from labyrinth_core.cli.options import game_cap_of
from labyrinth_core.experiments.compare import CompareConfig
from labyrinth_core.experiments.config import UNCAPPED_GAME_SECONDS, ExperimentConfig
from labyrinth_core.experiments.observe import ObserveConfig
from labyrinth_core.experiments.practice import PracticeConfig
from labyrinth_core.experiments.weights import WeightsConfig
from labyrinth_core.sessions.config import SessionConfig

CONFIGS = (ObserveConfig, PracticeConfig, CompareConfig, WeightsConfig)
SHARED = ("maze", "trials", "seed", "player", "demos_dir", "max_game_seconds")

# computed before the shared fields moved to ExperimentConfig (commit fce70d6): folders made then resume now
FINGERPRINTS = [
    (ObserveConfig(), "7de3b3715222b706"),
    (PracticeConfig(), "943e675559f93d47"),
    (CompareConfig(), "4599affa99501629"),
    (
        ObserveConfig(
            maze="brio-hard", demos=[2, 3], trials=4, games=3, seed=7, max_game_seconds=120.0, player="teacher"
        ),
        "ec4ee4979dcc1cd1",
    ),
    (
        PracticeConfig(
            maze="brio-hard", demos=[2], trials=3, practice_games=5, test_games=2, seed=7, max_game_seconds=120.0
        ),
        "db9d75fce7c74272",
    ),
    (
        CompareConfig(
            maze="brio-hard",
            learners=["direct", "primitives"],
            trials=3,
            seed=7,
            games={"direct": 50},
            max_game_seconds=120.0,
        ),
        "8ba0615043b6ec9d",
    ),
]

# the order of the keys in a saved config (summary.json, config.json), as before the move
SAVED_ORDER = {
    ObserveConfig: ["maze", "demos", "trials", "games", "seed", "player", "demos_dir", "max_game_seconds"],
    PracticeConfig: ["maze", "demos", "trials", "practice_games", "test_games", "q", "seed", "player", "demos_dir"],
    CompareConfig: ["maze", "learners", "trials", "games", "seed", "lockstep", "max_game_seconds", "observed_games"],
    WeightsConfig: ["maze", "demos", "trials", "practice_games", "test_games", "q", "seed", "player", "demos_dir"],
}


@pytest.mark.parametrize(("cfg", "expected"), FINGERPRINTS)
def test_a_configs_fingerprint_is_the_one_computed_before_the_move(cfg, expected):
    assert cfg.fingerprint() == expected


@pytest.mark.parametrize("config", CONFIGS)
def test_a_saved_config_lists_its_fields_in_the_order_it_always_did(config):
    keys = list(config().model_dump(mode="json"))
    assert keys[: len(SAVED_ORDER[config])] == SAVED_ORDER[config]
    assert sorted(keys) == sorted(config.model_fields)
    assert config.model_validate(config().model_dump(mode="json")) == config()


@pytest.mark.parametrize("config", CONFIGS)
def test_every_experiment_has_the_shared_fields_with_the_same_bounds(config):
    assert issubclass(config, ExperimentConfig)
    for name in SHARED:
        assert repr(config.model_fields[name]) == repr(ExperimentConfig.model_fields[name]), name
    assert config().max_game_seconds == UNCAPPED_GAME_SECONDS
    for field, bad in (("seed", -1), ("trials", 0), ("max_game_seconds", 0.0)):
        with pytest.raises(ValidationError, match=field):
            config(**{field: bad})


@pytest.mark.parametrize(
    "command", [["experiment", "compare", "--out", "x"], ["experiment", "observe", "--out", "x"], ["play"]]
)
def test_the_commands_and_sessions_default_to_the_same_game_cap(command):
    args = build_parser().parse_args(command)
    assert game_cap_of(args) == UNCAPPED_GAME_SECONDS == SessionConfig().max_game_seconds
