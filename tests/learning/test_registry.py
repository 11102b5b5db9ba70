"""One learner registry: compare's, the sessions', the CLI's and `play`'s learners are its entries,
with the seed keys and default games that stored results were made with."""

from __future__ import annotations

import importlib
from typing import get_args

import pytest

from labyrinth_core.cli.main import build_parser
from labyrinth_core.experiments import compare
from labyrinth_core.learning.practice.config import PracticeLearnerConfig
from labyrinth_core.learning.registry import (
    PLAYABLE,
    PRACTICE_LEARNERS,
    PRIMITIVE_LEARNERS,
    REGISTRY,
    learner,
)
from labyrinth_core.policies import POLICIES
from labyrinth_core.sessions import config as sessions_config
from labyrinth_core.sessions.config import session_config

# the keys pick each learner's random numbers and the games are compare's defaults: fixed forever
PINNED = {"primitives": (2, 2_000), "primitives2": (3, 2_000), "direct": (0, 20_000), "direct-observed": (1, 20_000)}


def test_the_practising_learners_keep_their_names_seed_keys_and_default_games():
    assert PRACTICE_LEARNERS == tuple(PINNED)
    assert {n: (REGISTRY[n].key, REGISTRY[n].default_games) for n in PRACTICE_LEARNERS} == PINNED
    assert PRIMITIVE_LEARNERS == ("primitives", "primitives2")
    assert compare.CompareConfig().games_of("direct") == 20_000
    assert compare.CompareConfig(learners=["primitives2"]).games_of("primitives2") == 2_000


def test_compare_and_the_sessions_list_the_registrys_learners():
    assert list(compare.LEARNERS) == list(PRACTICE_LEARNERS)
    assert all(compare.LEARNERS[n] is REGISTRY[n] for n in PRACTICE_LEARNERS)
    assert set(compare.RUNNERS) == {REGISTRY[n].kind for n in PRACTICE_LEARNERS}
    assert sessions_config.LEARNERS == PRACTICE_LEARNERS
    assert get_args(sessions_config.LearnerName) == PRACTICE_LEARNERS  # the app's menu lists these
    for name in PRACTICE_LEARNERS:
        assert session_config(learner=name).is_primitive == (REGISTRY[name].kind == "primitive")


def test_the_commands_offer_the_registrys_learners():
    def sub(parser, dest: str) -> dict:
        return next(a for a in parser._actions if a.dest == dest).choices

    top = sub(build_parser(), "command")
    choices = next(a for a in sub(top["practice"], "practice_command")["start"]._actions if a.dest == "learner")
    assert tuple(choices.choices) == PRACTICE_LEARNERS
    learners = next(a for a in sub(top["experiment"], "experiment_command")["compare"]._actions if a.dest == "learners")
    assert all(n in learners.help for n in PRACTICE_LEARNERS)


def test_play_plays_the_registrys_learned_policies():
    learned = {name for name, row in POLICIES.items() if row.factory.startswith("labyrinth_core.learning")}
    assert learned == set(PLAYABLE)
    for policy, name in PLAYABLE.items():
        assert REGISTRY[name].policy == policy and not REGISTRY[name].practises
        module, _, function = POLICIES[policy].factory.partition(":")
        assert callable(getattr(importlib.import_module(module), function))


def test_a_primitive_learners_practice_settings_carry_its_reward_and_q():
    base = PracticeLearnerConfig()
    assert learner("primitives").practice_config(base, "lwpr").reward.kind == "paper"
    got = learner("primitives2").practice_config(None, "tables")
    assert (got.q, got.reward.kind) == ("tables", "direct")
    assert session_config(learner="primitives2", q="lwpr").practice == learner("primitives2").practice_config(
        None, "lwpr"
    )
    with pytest.raises(ValueError, match="does not practise"):
        learner("direct").practice_config(base, "tables")
    with pytest.raises(ValueError, match="unknown learner 'dreaming'"):
        learner("dreaming")
