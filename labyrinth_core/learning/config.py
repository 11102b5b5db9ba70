"""The learner's settings: one pydantic model, saved with every experiment's results."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from ..segmentation.recognizers import SegmenterConfig
from ..sim.strict import StrictModel


class MetricConfig(StrictModel):
    """Weights of the memory's distance on each (scaled to -1..1) state dimension (the paper's Eq. 1)."""

    position: float = Field(100.0, ge=0, description="weight on marble x and y")
    velocity: float = Field(10.0, ge=0, description="weight on marble vx and vy")
    tilt: float = Field(1.0, ge=0, description="weight on board tilt x and y")

    def weights(self) -> tuple[float, float, float, float, float, float]:
        return (self.position, self.position, self.velocity, self.velocity, self.tilt, self.tilt)


class SubgoalConfig(StrictModel):
    """Kernel regression over the N nearest experiences of the selected type (the paper's Eq. 2)."""

    neighbours: int = Field(4, ge=2, le=6, description="N: experiences averaged into a subgoal")
    kernel_width: float = Field(4.0, gt=0, description="s in K(d) = exp(-d^2 / s), d the weighted distance")
    progress_window: float | None = Field(
        0.06,
        gt=0,
        description="m: only experiences that started within this distance along the marked path of the "
        "ball take part in a lookup (None: the whole memory, as in the paper)",
    )


class ActionConfig(StrictModel):
    """Locally weighted regression of commands on (state, subgoal) in the canonical frame."""

    centres: int = Field(48, ge=1, le=512, description="local linear models per primitive type")
    bandwidth: float = Field(1.0, gt=0, description="kernel width in standardised feature units")
    ridge: float = Field(1e-2, ge=0, description="ridge penalty of each local fit")
    # The board's own tilt is left out by default: the tilt follows the last command at a limited
    # rate, so in the teacher's data it predicts the next command almost perfectly, and a model given
    # it learns "keep the tilt you have" (causal confusion). Off the teacher's states that holds a
    # wrong tilt for seconds: a ball pressed into a corner it was never shown stayed there until the
    # 4 s timeout. Without it (measured by `labyrinth experiment observe`, 12 trials x 3 games, seed 7):
    # brio-medium, 5 demonstrations, 29.6 s -> 22.5 s and 0.14 -> 0.06 falls per game.
    features: tuple[Literal["offset", "velocity", "tilt", "goal_velocity", "goal_tilt"], ...] = Field(
        ("offset", "velocity", "goal_velocity"),
        min_length=1,
        description="inputs: subgoal minus ball position, ball velocity, board tilt, subgoal velocity, subgoal tilt",
    )
    # How inputs are standardised. In a wall's frame (every type but Guide) the subgoal lies on the
    # wall, so the offset's normal component varies in the teacher's data only by the wall's give, a
    # tenth of a millimetre: scaled on its own, a ball 5 mm off its wall looked 50 standard deviations
    # out, and the local models ran on along slopes fitted over that give to commands no teacher gave
    # (on the spiral maze they tilted a ball that bounced off a corner across its corridor, into the
    # hole at the far end). There both components of each 2-D input share one scale. In a Guide's
    # frame (+x toward the subgoal) the offset across that line is the error the player steers
    # against, small because the player kept it small: each component keeps its own scale. Measured
    # with `labyrinth experiment observe --demos 5 --trials 30 --test-games 3 --seed 7`, time x the
    # teacher's ("component" / "vector" / "walls"): brio-medium 0.99 / 1.01 / 1.03, brio-easy
    # 1.35 / 1.14 / 1.20, spiral 4.29 / 1.09 / 1.11, slalom 4.19 / 5.88 / 3.56.
    scaling: Literal["walls", "vector", "component"] = Field(
        "walls",
        description="how inputs are standardised: 'walls', one scale per 2-D input (both its components) in "
        "the frames a wall sets and one per component in a Guide's; 'vector' or 'component' for every type",
    )

    # Each input is clipped to the range it had in the demonstrations: a local model is linear, so past
    # its data it runs on without bound; clipped, it does what the teacher did at the nearest state
    # shown (on the spiral, falls 0.3 -> 0 a game). Measured as above, time x the teacher's
    # (off / on): brio-medium 1.03 / 1.01, brio-easy 1.20 / 1.18, spiral 1.11 / 0.81,
    # slalom 3.56 / 3.80, brio-hard 2.25 / 2.20.
    clip_inputs: bool = Field(True, description="clip each input to the range it had in the demonstrations")


class TerminationConfig(StrictModel):
    """When a running primitive ends: subgoal reached, a critical event, or a timeout."""

    timeout: float = Field(4.0, gt=0, description="s: the paper ends every primitive after 4 s")
    reach_tolerance: float = Field(0.006, gt=0, description="m: the subgoal is reached within this distance")
    settle_speed: float = Field(0.02, gt=0, description="m/s: below this a ball in a corner has settled")
    contact_tolerance: float = Field(0.0015, ge=0, description="m: a ball this close to a wall's face touches it")
    release_tolerance: float = Field(0.004, ge=0, description="m: ... and has left it only beyond this gap")
    min_steps: int = Field(3, ge=1, description="control steps every primitive runs at least")


class PiecesConfig(StrictModel):
    """Curved observed primitives are stored as chains of straight pieces (see pieces.py)."""

    split: bool = True
    tolerance: float = Field(0.005, gt=0, description="m: how far a piece's path may stray from its chord")
    min_steps: int = Field(8, ge=2, description="shortest piece, in control steps")
    continuation_every: int = Field(
        10, ge=0, description="steps between the states from which the rest of a primitive is also stored (0: none)"
    )


class LearnerConfig(StrictModel):
    segmenter: SegmenterConfig = Field(
        default_factory=SegmenterConfig,
        description="how the demonstrations are cut into primitive instances (segmentation/recognizers.py)",
    )
    metric: MetricConfig = Field(default_factory=MetricConfig)
    subgoal: SubgoalConfig = Field(default_factory=SubgoalConfig)
    action: ActionConfig = Field(default_factory=ActionConfig)
    termination: TerminationConfig = Field(default_factory=TerminationConfig)
    pieces: PiecesConfig = Field(default_factory=PiecesConfig)
    failure_scale: float | None = Field(
        10.0,
        gt=1,
        description="within one game, the distances of the experiences that chose and shaped a primitive that "
        "ended in a fall or reset are multiplied by this (None: never; the memory itself is not changed)",
    )
    command_noise: float = Field(
        0.002, ge=0, le=0.05, description="rad: seeded noise on every command, so test games differ as a hand's do"
    )
    learn_from_failed_games: bool = Field(
        True,
        description="the database admits completed demonstrations that fell into a hole or were reset (their "
        "failed primitives are left out either way); False: only games with no failures, as the paper's",
    )
