"""The practice learner's settings (the paper's section "Learning From Practice")."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

CELLS_PER_DIM = 5  # the paper: each of the 6 dimensions quantised into five cells


def _edges(inner: float, outer: float) -> tuple[float, float, float, float]:
    return (-outer, -inner, inner, outer)


class CellEdges(BaseModel):
    """Where the 5 cells of each dimension of a relative query (q - x_i, in the memory's -1..1
    scaled units) begin and end: 4 increasing edges, the centre cell the smallest."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    position: tuple[float, float, float, float] = Field(
        _edges(0.04, 0.16), description="edges on marble x and y (scaled units: 1 is half the memory's span)"
    )
    velocity: tuple[float, float, float, float] = Field(_edges(0.15, 0.5), description="edges on marble vx and vy")
    tilt: tuple[float, float, float, float] = Field(_edges(0.15, 0.5), description="edges on board tilt x and y")

    @model_validator(mode="after")
    def _increasing(self) -> CellEdges:
        for name in ("position", "velocity", "tilt"):
            e = getattr(self, name)
            if any(b <= a for a, b in zip(e, e[1:])):
                raise ValueError(f"cell edges for {name} must increase strictly, got {e}")
        return self

    def per_dimension(self) -> tuple[tuple[float, ...], ...]:
        return (self.position, self.position, self.velocity, self.velocity, self.tilt, self.tilt)


class RewardConfig(BaseModel):
    """The paper's reward terms (`paper`) and the direct baseline's (`direct`, PRIMITIVES2)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    kind: Literal["paper", "direct"] = "paper"
    no_progress_cm: float = Field(
        0.0, ge=0, description="cm along the path: a primitive that gained no more than this made no progress"
    )
    corner_speed: float = Field(
        0.02, gt=0, description="m/s: a ball against two walls slower than this is stable in the corner"
    )
    corner_stall_is_failure: bool = Field(
        True,
        description="a primitive that starts and ends at rest in the same corner rolled into nothing: scored "
        "without the corner, learning goes on (see reward.py); False: every arrival in a corner restarts "
        "learning, as the paper says of repeat visits",
    )
    direct_corner_restart: bool = Field(
        True,
        description="under the direct reward (PRIMITIVES2) learning still stops and restarts at a corner, as "
        "under the paper's; False: the corner is nothing special there, as the paper's PRIMITIVES2 removes it",
    )


class LwprQConfig(BaseModel):
    """The LWPR model of each experience's Q over the relative query (see learning/lwpr/)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    init_d: float = Field(
        50.0,
        gt=0,
        description="distance metric of a new receptive field (relative query units: "
        "a field first spans about 1/sqrt(init_d), a cell's width near the centre)",
    )
    init_alpha: float = Field(50.0, gt=0, description="learning rate of the distance metric")
    w_gen: float = Field(0.2, gt=0, lt=1, description="a query activating no field above this makes a new one")
    trust_after: float | None = Field(
        None,
        gt=0,
        description="updates a field needs before it predicts (Q = C until then); None: the "
        "reference's 2 x 6. Measured: trusting a field after one update let its untrained slope reach far "
        "queries and practice fell apart (108 s a game after 30 practice games)",
    )


class PracticeLearnerConfig(BaseModel):
    """Q values on every stored experience and how they scale its distance."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    q: Literal["tables", "lwpr"] = Field("tables", description="how each experience's Q_i(q) is represented")
    scale: Literal["v1", "v2"] = Field(
        "v2",
        description="v1: d * C / Q (the paper's Eq. 3); v2: d * exp((C - Q) / beta) (Eq. 4, the paper's simulations)",
    )
    c: float = Field(
        20_000.0,
        gt=0,
        description="C: every Q starts here and is the scale's neutral point (Q above C pulls an experience "
        "nearer, below C pushes it away). 20,000 is about the value of a good primitive on the way to a corner "
        "(the 30,000 corner reward discounted by 0.8 over two primitives): an experience that keeps leading to "
        "corners and the goal ends above C, one that leads to a hole (-50,000) or to no progress far below. "
        "A C as large as the largest penalty (50,000) makes every experience tried look worse than the untried "
        "ones, and practice degrades (measured: a test agent stuck falling into one hole until the cap). v1 "
        "stays positive through v1_floor; v2 starts neutral (scale 1) whatever C is",
    )
    beta: float = Field(20_000.0, gt=0, description="beta of version 2 (the paper: typically 20,000)")
    v1_floor: float = Field(
        0.01,
        gt=0,
        lt=1,
        description="version 1 divides by max(Q, v1_floor * C): Q can go to 0 or below after a hole, the scale "
        "stays positive and at most 1 / v1_floor",
    )
    alpha: float = Field(
        0.5,
        gt=0,
        le=1,
        description="learning rate of Eq. 5: a cell is visited a handful of times in 300 games, so each visit "
        "must move its Q a long way; the games' command noise is small, so one outcome is a fair sample",
    )
    gamma: float = Field(0.8, ge=0, le=1, description="discount of Eq. 5 (the paper: typically 0.8)")
    candidates: int | None = Field(
        8,
        ge=1,
        le=64,
        description="the experiences of each primitive type nearest to the query by the observed distance "
        "(Eq. 1) are the ones practice re-ranks; the others keep out of the lookup, so an experience from "
        "elsewhere on the board never looks near because its Q is still C (at least N: practice starts neutral). "
        "None: every experience's distance is scaled, as in the paper",
    )
    edges: CellEdges = Field(default_factory=CellEdges)
    lwpr: LwprQConfig = Field(default_factory=LwprQConfig)
    reward: RewardConfig = Field(default_factory=RewardConfig)
