"""Settings of an LWPR learner: the reference implementation's parameters and defaults.

The defaults are those of the LWPR library by Klanke & Vijayakumar (`lwpr_init_model`), so a
model built with `LWPRConfig()` behaves like the reference one built with no settings changed.
Values that depend on the input size (`init_D`, `norm_in`) may be one number for every input or
one per input; `LWPR` checks their length against `n_in`.
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

Positive = float | tuple[float, ...]


def _all_positive(value: Positive) -> bool:
    values = value if isinstance(value, tuple) else (value,)
    return len(values) > 0 and all(v > 0 for v in values)


class LWPRConfig(BaseModel):
    """One LWPR model's settings (input and output units are the caller's, before `norm_in`/`norm_out`)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    init_D: Positive = Field(
        25.0,
        description="distance metric of a new field, in normalised input units: one number (D = value * I) "
        "or the diagonal",
    )
    init_alpha: float = Field(50.0, gt=0, description="learning rate of the distance metric's gradient descent")
    w_gen: float = Field(0.1, gt=0, lt=1, description="a sample activating no field above this makes a new field")
    w_prune: float = Field(
        1.0,
        gt=0,
        le=1,
        description="two fields both activated above this: the one with the larger error goes "
        "(1.0 never prunes, the reference's default)",
    )
    init_lambda: float = Field(0.999, gt=0, le=1, description="forgetting factor of a new projection")
    final_lambda: float = Field(0.99999, gt=0, le=1, description="forgetting factor it tends to")
    tau_lambda: float = Field(0.9999, gt=0, le=1, description="rate of that annealing, per update of the field")
    penalty: float = Field(1e-6, ge=0, description="weight of the sum of squared D entries in the field's cost")
    meta: bool = Field(False, description="learn the metric's learning rates too (incremental delta-bar-delta)")
    meta_rate: float = Field(250.0, gt=0, description="learning rate of that second-order learning")
    diag_only: bool = Field(True, description="learn only the diagonal of the distance metric")
    update_D: bool = Field(True, description="learn the distance metric at all (off: every field keeps init_D)")
    add_threshold: float = Field(
        0.5,
        gt=0,
        le=1,
        description="a field gains a projection when the last one cut the leave-one-out error to "
        "below this fraction of the one before",
    )
    init_n_reg: int = Field(
        2,
        ge=2,
        description="projections a new field starts with (at most n_in; two, so the first added one "
        "has an error to be compared with)",
    )
    init_S2: float = Field(1e-10, gt=0, description="initial sum of squared projections of a new projection")
    kernel: Literal["gaussian", "bisquare"] = Field("gaussian", description="activation as a function of distance")
    norm_in: Positive = Field(1.0, description="inputs are divided by this (one number or one per input)")
    norm_out: float = Field(1.0, gt=0, description="outputs are divided by this while learning")
    predict_cutoff: float = Field(0.001, ge=0, lt=1, description="fields activated at most this much do not predict")
    trust_after: float | None = Field(
        None,
        gt=0,
        description="updates (forgetting-weighted) a field needs before it predicts; None: 2 * n_in, the reference's",
    )
    default: float = Field(
        0.0,
        description="the prediction, in output units, where no trusted field is activated above predict_cutoff "
        "(the reference predicts 0; learning from practice sets its initial Q here)",
    )

    @model_validator(mode="after")
    def _makes_sense(self) -> LWPRConfig:
        if not _all_positive(self.init_D):
            raise ValueError(f"init_D must be positive, got {self.init_D}")
        if not _all_positive(self.norm_in):
            raise ValueError(f"norm_in must be positive, got {self.norm_in}")
        if self.w_gen >= self.w_prune:
            raise ValueError(
                f"w_gen ({self.w_gen}) must be below w_prune ({self.w_prune}): a new field would be pruned at once"
            )
        if self.init_lambda > self.final_lambda:
            raise ValueError(f"init_lambda ({self.init_lambda}) must not exceed final_lambda ({self.final_lambda})")
        return self

    def per_input(self, name: Literal["init_D", "norm_in"], n_in: int) -> tuple[float, ...]:
        """`init_D` or `norm_in` as one value per input, checked against the model's input size."""
        value = getattr(self, name)
        if not isinstance(value, tuple):
            return (float(value),) * n_in
        if len(value) != n_in:
            raise ValueError(f"{name} has {len(value)} values for {n_in} inputs")
        return value
