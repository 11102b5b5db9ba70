"""The presets (learning/presets.py): `default` is today's default, `paper` is pinned field by field, and
each switch the paper preset turns off changes what happens in a small game or scoring."""

from __future__ import annotations

import numpy as np
import pytest

from labyrinth_core.cli.experiment_options import PRESET_NAMES
from labyrinth_core.demos.gamefile import GameFile
from labyrinth_core.experiments.compare import CompareConfig
from labyrinth_core.experiments.observe import ObserveConfig
from labyrinth_core.experiments.practice import PracticeConfig
from labyrinth_core.learning.build import agent_from_games
from labyrinth_core.learning.config import LearnerConfig, SubgoalConfig
from labyrinth_core.learning.practice.config import PracticeLearnerConfig, RewardConfig
from labyrinth_core.learning.practice.learner import PracticeLearner
from labyrinth_core.learning.practice.loop import play_game
from labyrinth_core.learning.practice.reward import Outcome, RewardModel
from labyrinth_core.learning.presets import PRESETS, UnknownPreset, preset
from labyrinth_core.sim.game import GameRules
from labyrinth_core.sim.progress import PathProgress
from tests.helpers import MEDIUM, R, corridor

# The paper preset, every field: a default changed elsewhere must not change it unseen.
PAPER_LEARNER = {
    "segmenter": {
        "min_slide": 0.012,
        "clear_gap": 0.003,
        "approach": 0.015,
        "level_tilt": 0.02,
        "corner_hold": "into_walls",
        "subgoal_velocity": "arrival",
        "min_guide_steps": 6,
        "min_guide_travel": 0.003,
        "min_steps": 2,
        "corner_gap": 0.0035,
        "corner_radius": 0.008,
        "settle_speed": 0.03,
        "bounce_seconds": 0.5,
        "bounce_gap": 0.006,
        "detector": {
            "gap_tol": 0.0003,
            "gap_noise_sigmas": 4.0,
            "normal_speed_tol": 0.02,
            "release_accel": 0.05,
            "press_accel": 0.03,
            "rest_speed": 0.01,
            "persist_seconds": 0.1,
            "impact_dv": 0.03,
            "max_hole_steps": 2,
            "hover_seconds": 0.25,
            "hover_gap": 0.0007,
            "min_contact_steps": 2,
            "end_reach": 0.006,
            "corner_angle_deg": 45.0,
            "gravity": 9.81,
        },
    },
    "metric": {"position": 100.0, "velocity": 10.0, "tilt": 1.0},
    "subgoal": {"neighbours": 4, "kernel_width": 4.0, "progress_window": None},
    "action": {
        "centres": 48,
        "bandwidth": 1.0,
        "ridge": 0.01,
        "features": ["offset", "velocity", "goal_velocity"],
        "scaling": "walls",
        "clip_inputs": True,
    },
    "termination": {
        "timeout": 4.0,
        "reach_tolerance": 0.006,
        "settle_speed": 0.02,
        "contact_tolerance": 0.0015,
        "release_tolerance": 0.004,
        "min_steps": 3,
    },
    "pieces": {"split": False, "tolerance": 0.005, "min_steps": 8, "continuation_every": 0},
    "failure_scale": None,
    "command_noise": 0.0,
    "learn_from_failed_games": False,
}
PAPER_PRACTICE = {
    "q": "tables",
    "scale": "v2",
    "c": 20000.0,
    "beta": 20000.0,
    "v1_floor": 0.01,
    "alpha": 0.5,
    "gamma": 0.8,
    "candidates": None,
    "edges": {
        "position": [-0.16, -0.04, 0.04, 0.16],
        "velocity": [-0.5, -0.15, 0.15, 0.5],
        "tilt": [-0.5, -0.15, 0.15, 0.5],
    },
    "lwpr": {"init_d": 50.0, "init_alpha": 50.0, "w_gen": 0.2, "trust_after": None},
    "reward": {
        "kind": "paper",
        "no_progress_cm": 0.0,
        "corner_speed": 0.02,
        "corner_stall_is_failure": False,
        "direct_corner_restart": False,
    },
}


def test_the_paper_preset_is_pinned_field_by_field() -> None:
    paper = preset("paper")
    assert paper.name == "paper"
    assert paper.learner.model_dump(mode="json") == PAPER_LEARNER
    assert paper.practice.model_dump(mode="json") == PAPER_PRACTICE
    assert paper.figure_scale == "v1"  # Figure 4's bottom panel: version 1 and tables


def test_the_default_preset_is_todays_default() -> None:
    default = preset("default")
    assert default.learner == LearnerConfig() and default.practice == PracticeLearnerConfig()
    assert default.figure_scale is None and PracticeConfig().figure_scale is None


def test_the_paper_preset_differs_from_the_default_only_in_its_switches() -> None:
    paper, default = preset("paper"), preset("default")
    switched = {
        ("pieces", "split"),
        ("pieces", "continuation_every"),
        ("subgoal", "progress_window"),
        ("failure_scale",),
        ("command_noise",),
        ("learn_from_failed_games",),
    }

    def leaves(d: dict, path: tuple = ()) -> dict:
        out = {}
        for k, v in d.items():
            out |= leaves(v, (*path, k)) if isinstance(v, dict) else {(*path, k): v}
        return out

    a, b = leaves(paper.learner.model_dump()), leaves(default.learner.model_dump())
    assert {k for k in a if a[k] != b[k]} == switched
    a, b = leaves(paper.practice.model_dump()), leaves(default.practice.model_dump())
    assert {k for k in a if a[k] != b[k]} == {
        ("candidates",),
        ("reward", "corner_stall_is_failure"),
        ("reward", "direct_corner_restart"),
    }


def test_a_preset_is_named_or_refused_in_words() -> None:
    assert PRESET_NAMES == PRESETS
    with pytest.raises(UnknownPreset, match="unknown preset 'papers': choose from default, paper"):
        preset("papers")


def test_the_new_switches_at_their_defaults_keep_every_saved_fingerprint() -> None:
    # computed by the code before the presets existed (commit 935c061): old folders still resume
    assert ObserveConfig().fingerprint() == "7de3b3715222b706"
    assert PracticeConfig().fingerprint() == "943e675559f93d47"
    assert CompareConfig().fingerprint() == "4599affa99501629"
    old = PracticeConfig.from_options(q="tables", scale="v1", reward="direct", maze="brio-easy")
    assert old.fingerprint() == "fcb0b4e4daa350c0"
    # a preset's own settings are another experiment
    assert ObserveConfig(preset="paper", learner=preset("paper").learner).fingerprint() != ObserveConfig().fingerprint()


# --- each switch changes behaviour ---------------------------------------------------------------


def test_without_command_noise_two_seeds_play_the_same_game(shipped_demos: list[GameFile]) -> None:
    noisy = agent_from_games(MEDIUM, shipped_demos[:1], LearnerConfig(failure_scale=None))
    plain = agent_from_games(MEDIUM, shipped_demos[:1], LearnerConfig(failure_scale=None, command_noise=0.0))
    rules = GameRules(max_game_seconds=3.0)  # a few hundred control steps

    def commands(agent, seed: int) -> np.ndarray:
        return play_game(MEDIUM, agent, seed=seed, rules=rules).recording.arrays()["command"]

    assert not np.array_equal(commands(noisy, 1), commands(noisy, 2))
    assert np.array_equal(commands(plain, 1), commands(plain, 2))


def test_practice_rescales_every_experience_without_a_candidate_limit(shipped_demos: list[GameFile]) -> None:
    config = LearnerConfig(failure_scale=None, subgoal=SubgoalConfig(progress_window=None))
    agent = agent_from_games(MEDIUM, shipped_demos[:1], config)
    memory = agent.memory
    query = memory.states[0] + np.array([0.002, 0.002, 0.0, 0.0, 0.0, 0.0])  # near experience 0, not on it
    biggest = max(memory.by_kind.values(), key=len)
    assert len(biggest) > 8
    far = int(biggest[np.argmax(memory.raw_distances(query)[biggest])])  # never among the 8 nearest of its type

    def pull_far_in(_query: np.ndarray, experiences: np.ndarray) -> np.ndarray:
        return np.where(experiences == far, 1e-30, 1.0)

    for candidates, chosen in ((8, False), (None, True)):
        learner = PracticeLearner.attach(agent, PracticeLearnerConfig(candidates=candidates))
        learner.scale = pull_far_in
        assert (agent.decide(query).nearest == far) is chosen


CORRIDOR = corridor()
STILL = (0.0, 0.0, 0.0, 0.0)
CORNER = (R, R, *STILL)  # against the frame's bottom and left walls


def _reward(**config) -> RewardModel:
    return RewardModel(CORRIDOR, PathProgress(CORRIDOR), RewardConfig(**config), 0.02)


def test_a_stall_in_a_corner_restarts_learning_only_when_it_is_not_a_failure() -> None:
    for is_failure in (True, False):
        model = _reward(corner_stall_is_failure=is_failure)
        model.score(Outcome((0.02, 0.02, *STILL), CORNER, 50))  # arrived
        stalled = model.score(Outcome(CORNER, CORNER, 200, timed_out=True))
        assert stalled.restart is not is_failure


def test_primitives2_restarts_at_a_corner_only_with_its_switch() -> None:
    for restart in (True, False):
        scored = _reward(kind="direct", direct_corner_restart=restart).score(Outcome((0.02, 0.02, *STILL), CORNER, 50))
        assert scored.restart is restart and "corner" not in scored.terms
    paper = _reward(direct_corner_restart=False).score(Outcome((0.02, 0.02, *STILL), CORNER, 50))
    assert paper.restart  # the paper's own reward restarts at a corner whatever the switch


def test_a_database_without_failed_games_leaves_out_the_games_that_fell() -> None:
    from types import SimpleNamespace

    from labyrinth_core.demos.store import DemoStore
    from labyrinth_core.learning.build import LearningError, database

    found, _ = DemoStore().scan(MEDIUM.name)
    clean = found[0]
    fell = SimpleNamespace(
        id="fell", meta=clean.meta.model_copy(update={"result": clean.meta.result.model_copy(update={"penalties": 1})})
    )

    class Store:
        root = "a test database"

        def __init__(self, entries: list) -> None:
            self.entries = entries

        def scan(self, maze: str, player: str | None = None) -> tuple[list, list]:
            return self.entries, []

    both = Store([clean, fell])
    assert [e.id for e in database(both, MEDIUM)] == [clean.id, "fell"]
    assert [e.id for e in database(both, MEDIUM, failed_games=False)] == [clean.id]
    with pytest.raises(LearningError, match="no failure-free completed demonstrations"):
        database(Store([fell]), MEDIUM, failed_games=False)
