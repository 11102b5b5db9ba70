"""The memory of observed primitive instances, indexed by the task state at their start.

Distances follow the paper's Eq. 1: every state dimension is scaled to -1..1 over the data in
memory, then d(x, q) = sum_j w_j (x_j - q_j)^2. Scaling and weighting fold into one factor
per dimension, applied to the stored states once, so a query costs one subtraction, a square
and a sum over the memory. Learning from practice changes behaviour by scaling each stored
experience's distance (C/Q or exp((C - Q)/beta)); that is one multiply by `scale`, an array
the practice learner may overwrite in place.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..segmentation.primitives import STATE_DIM, PrimitiveInstance, PrimitiveType
from .config import MetricConfig

KINDS: tuple[PrimitiveType, ...] = tuple(PrimitiveType)
KIND_CODE: dict[PrimitiveType, int] = {k: i for i, k in enumerate(KINDS)}


class EmptyMemoryError(ValueError):
    pass


class PrimitiveMemory:
    """Every stored instance: its start state (the index), type, subgoal and the instance itself."""

    def __init__(self, instances: Sequence[PrimitiveInstance], metric: MetricConfig | None = None) -> None:
        if len(instances) == 0:
            raise EmptyMemoryError("the memory needs at least one primitive instance")
        self.metric = metric or MetricConfig()
        self.instances: list[PrimitiveInstance] = list(instances)
        self.states = np.array([np.asarray(p.state, dtype=float) for p in self.instances]).reshape(-1, STATE_DIM)
        self.subgoals = np.array([np.asarray(p.subgoal, dtype=float) for p in self.instances]).reshape(-1, STATE_DIM)
        self.kinds = np.array([KIND_CODE[PrimitiveType(p.kind)] for p in self.instances], dtype=np.int64)
        if not (np.all(np.isfinite(self.states)) and np.all(np.isfinite(self.subgoals))):
            raise ValueError("primitive instances must have finite states and subgoals")
        self.lo = self.states.min(axis=0)
        self.hi = self.states.max(axis=0)
        span = self.hi - self.lo
        self.span = np.where(span > 1e-12, span, 1.0)  # a constant dimension scales by 1
        self.weights = np.asarray(self.metric.weights(), dtype=float)
        # scaled_j = 2 (x_j - lo_j) / span_j - 1, so w_j (scaled x_j - scaled q_j)^2 = (f_j (x_j - q_j))^2.
        self.factor = 2.0 * np.sqrt(self.weights) / self.span
        self.keys = self.states * self.factor
        self.scale = np.ones(len(self.instances))  # per-experience distance scale factors (practice)
        # Optional: how far along the maze's marked path each experience started (m), so a lookup
        # can leave out experiences from another part of the game (where the path passes twice).
        self.progress: np.ndarray | None = None
        self.by_kind: dict[int, np.ndarray] = {
            code: np.flatnonzero(self.kinds == code) for code in range(len(KINDS)) if np.any(self.kinds == code)
        }
        # the same, end to end (type by type, in by_kind's order) with where each type starts: for compiled loops
        self.kind_order = np.concatenate(list(self.by_kind.values()))
        self.kind_starts = np.cumsum([0, *map(len, self.by_kind.values())]).astype(np.int64)

    def __len__(self) -> int:
        return len(self.instances)

    def scaled(self, states: np.ndarray) -> np.ndarray:
        """States in the memory's -1..1 coordinates (unweighted): for plots and tests."""
        return 2.0 * (np.asarray(states, dtype=float) - self.lo) / self.span - 1.0

    def raw_distances(self, query: np.ndarray) -> np.ndarray:
        """d(x_i, q) of Eq. 1 for every stored experience, without the scale factors."""
        diff = self.keys - np.asarray(query, dtype=float) * self.factor
        return np.einsum("ij,ij->i", diff, diff)

    def distances(self, query: np.ndarray) -> np.ndarray:
        """The distances that decide: d(x_i, q) times each experience's scale factor."""
        return self.raw_distances(query) * self.scale

    def set_scale(self, scale: np.ndarray) -> None:
        scale = np.asarray(scale, dtype=float)
        if scale.shape != self.scale.shape or not np.all(np.isfinite(scale)) or np.any(scale <= 0):
            raise ValueError(f"scale factors must be {len(self)} positive finite numbers")
        self.scale[:] = scale

    def set_progress(self, progress: np.ndarray) -> None:
        progress = np.asarray(progress, dtype=float)
        if progress.shape != (len(self),):
            raise ValueError(f"progress must have one value per experience ({len(self)})")
        self.progress = progress

    def kind_of(self, index: int) -> PrimitiveType:
        return KINDS[int(self.kinds[index])]

    def counts(self) -> dict[str, int]:
        return {KINDS[c].value: len(ix) for c, ix in self.by_kind.items()}
