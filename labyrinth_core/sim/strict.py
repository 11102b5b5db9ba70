"""The strict pydantic base of the library's settings and data models: unknown fields refused
(a misspelt key in a file is an error, not a default), instances frozen, NaN and inf refused."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict


class StrictModel(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)
