"""Named, complete learner settings: `default` (this code's measured choices) and `paper` (Bentivegna,
Atkeson & Cheng to the letter, wherever the paper is specific).

`preset(name)` resolves a name to a `Preset`: the observation learner's settings (segmentation
included) and the practice learner's. Every departure of `default` from the paper is one switch
(a field), on in `default` and off in `paper`; docs/paper-preset.md lists them with the paper's
words. Where the paper gives no value, `paper` keeps the default's and its description says so.
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from ..errors import LabyrinthError
from .config import LearnerConfig, PiecesConfig, SubgoalConfig
from .practice.config import PracticeLearnerConfig, RewardConfig

PresetName = Literal["default", "paper"]
PRESETS: tuple[PresetName, ...] = ("default", "paper")
DEFAULT_PRESET: PresetName = "default"


class UnknownPreset(LabyrinthError):
    """A preset name that is not one of PRESETS."""


class Preset(BaseModel):
    """A preset resolved: its name, what it is, and every setting of both learners."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: PresetName
    description: str
    learner: LearnerConfig = Field(description="the observation learner (segmentation, memory, subgoals, actions)")
    practice: PracticeLearnerConfig = Field(description="learning from practice (Q values, scale, reward)")
    figure_scale: Literal["v1", "v2"] | None = Field(
        None,
        description="Figure 4's bottom panel (experiment practice's figure_scale): None, the run's first practised "
        "learner; 'v1' or 'v2', a tables learner of its own with that version of the scale",
    )


def _default() -> Preset:
    return Preset(
        name="default",
        description="this code's default: the paper's method with every measured departure switched on "
        "(docs/paper-preset.md); not the paper's method",
        learner=LearnerConfig(),
        practice=PracticeLearnerConfig(),
    )


def _paper() -> Preset:
    learner = LearnerConfig(
        # "Each time a primitive is observed ... a corresponding data point is stored": one per instance,
        # no straight pieces and no continuations
        pieces=PiecesConfig(split=False, continuation_every=0),
        # Eq. 2 over "the closest N stored experiences": the whole memory takes part
        subgoal=SubgoalConfig(progress_window=None),
        # learning from observation has no memory of the game's own failures
        failure_scale=None,
        # the paper adds no noise to the commands (its games differ by the hardware's, or its simulator's, own)
        command_noise=0.0,
        # "a database of 50 human games with no failures"
        learn_from_failed_games=False,
    )
    practice = PracticeLearnerConfig(
        # Eq. 3/4 scale "the distance" of every stored experience
        candidates=None,
        # every arrival in a corner restarts learning ("Subsequent visits to the same corner will also reset
        # learning"); PRIMITIVES2 removes the corner reward, the timeout and the no-progress penalty: no
        # corner restart there
        reward=RewardConfig(corner_stall_is_failure=False, direct_corner_restart=False),
    )
    return Preset(
        name="paper",
        description="the paper's method wherever it is specific: one memory entry per observed primitive, "
        "Eq. 2 over the whole memory, no command noise, no within-game failure memory, a database without "
        "failed games, practice scaling every experience's distance (version 2, as in Figure 5). "
        "Where the paper gives no value the default's is kept: the kernel width s = 4 of K(d) = exp(-d^2/s) "
        "over Eq. 1's d, C = 20,000, alpha = 0.5, the table cells' edges, the segmenter's thresholds and the "
        "action generator. Figure 4's bottom panel is a tables learner with version 1, as the paper's. Wall "
        "geometry while playing is not a switch yet (docs/paper-preset.md)",
        learner=learner,
        practice=practice,
        # "Figure 4 shows individual games ... after learning from practice (using version 1 of the distance
        # function scale factor and tables ...)"
        figure_scale="v1",
    )


def preset(name: str) -> Preset:
    """The preset called `name` (one of PRESETS), resolved."""
    if name == "default":
        return _default()
    if name == "paper":
        return _paper()
    raise UnknownPreset(f"unknown preset {name!r}: choose from {', '.join(PRESETS)}")
