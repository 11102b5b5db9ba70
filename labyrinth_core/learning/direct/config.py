"""The direct Q-learner's settings, as the paper gives them."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field


class DirectQConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    position_cell: float = Field(0.01, gt=0, description="m")
    velocity_cell: float = Field(0.1, gt=0, description="m/s")
    tilt_cell: float = Field(0.01, gt=0, description="rad")
    max_speed: float = Field(1.0, gt=0, description="m/s: faster balls share the outermost velocity cells")
    tilt_step: float = Field(0.01, gt=0, description="rad: each action changes each tilt by -step, 0 or +step")
    alpha: float = Field(0.2, gt=0, le=1)
    gamma: float = Field(0.999, ge=0, le=1)
    tau: float = Field(10.0, gt=0, description="soft-max temperature over (Q - Qinit)")
    q_init: float = -500.0
    reward_per_cm: float = Field(10.0, description="per cm travelled along the path towards the goal")
    step_reward: float = Field(-1.0, description="every control step")
    hole_reward: float = Field(-1000.0, description="a fall into a hole")
    hole_ends_lookahead: bool = Field(
        True,
        description="a fall is a terminal step of the Q update (True), or its look-ahead goes on from "
        "where the ball is put back (False); the paper does not say which",
    )
    goal_reward: float = Field(0.0, description="reaching the goal (ends the game)")
    reset_reward: float | None = Field(
        None,
        description="None: the paper's (the step at which the ball is moved on after 15 s without progress is "
        "an ordinary step); a number: that step's reward, and it ends the look-ahead where a hole does. Not the "
        "paper's: to measure what the learner makes of resets that cost it nothing",
    )
    observed_passes: int = Field(20, ge=0, description="passes over the observed games' transitions")
