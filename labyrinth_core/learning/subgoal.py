"""Subgoal generation: kernel regression over the N nearest experiences of the selected type (Eq. 2).

theta(q) = sum_i theta_i K(d_i) / sum_i K(d_i) with K(d) = exp(-d^2 / s), d the (scaled)
distance of Eq. 1. The weights are computed relative to the nearest one, exp(-(d_i^2 - d_min^2)/s),
which is the same ratio but never underflows to 0/0 far from the data.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numba
import numpy as np

from ..segmentation.primitives import PrimitiveType
from .memory import KIND_CODE, PrimitiveMemory
from .selection import select_primitive


def kernel_weights(d: np.ndarray, s: float) -> np.ndarray:
    """Normalised weights K(d_i) / sum K(d) for distances d, K(d) = exp(-d^2/s)."""
    d2 = np.asarray(d, dtype=float) ** 2
    # The reductions called directly (the ndarray methods' wrappers cost more than the work on a few
    # values); (min - d2) / s is -(d2 - min) / s exactly.
    k = np.exp((np.minimum.reduce(d2) - d2) / s)
    return k / np.add.reduce(k)


def kernel_regression(values: np.ndarray, d: np.ndarray, s: float) -> np.ndarray:
    """The kernel-weighted mean of `values` (rows) given their distances d to the query."""
    return kernel_weights(d, s) @ np.asarray(values, dtype=float)


def nearest_of_kind(memory: PrimitiveMemory, distances: np.ndarray, kind: PrimitiveType, n: int) -> np.ndarray:
    """Indices (into memory) of the n nearest experiences of `kind`, nearest first."""
    idx = memory.by_kind.get(KIND_CODE[kind])
    if idx is None:
        return np.empty(0, dtype=np.int64)
    d = distances[idx]
    # The array methods, not np.argpartition / np.argsort: the same result without their wrappers.
    if len(idx) > n:
        part = d.argpartition(n - 1)[:n]
        return idx[part[d[part].argsort()]]
    return idx[d.argsort()]


def nearest_of_each_kind(memory: PrimitiveMemory, distances: np.ndarray, n: int) -> np.ndarray:
    """Indices of the n nearest experiences (finite distance) of every type, in no particular order."""
    if n < 1:
        raise ValueError(f"n must be at least 1, got {n}")
    out = np.empty(len(distances), dtype=np.int64)
    found = _nearest_of_each_kind(distances, memory.kind_order, memory.kind_starts, n, out)
    if found >= 0:
        return out[:found]
    # Two experiences tie for the n-th place: numpy's choice between them, as before the compiled loop.
    chosen = []
    for idx in memory.by_kind.values():
        if len(idx) > n:
            idx = idx[distances[idx].argpartition(n - 1)[:n]]
        chosen.append(idx)
    cand = np.concatenate(chosen)
    return cand[np.isfinite(distances[cand])]


@numba.njit(cache=True)
def _nearest_of_each_kind(d: np.ndarray, order: np.ndarray, starts: np.ndarray, n: int, out: np.ndarray) -> int:
    """The experiences order[starts[g]:starts[g + 1]] of each type g: the n of smallest distance d among them, those
    with a finite one, into out; returns how many, or -1 where a type's n-th and (n+1)-th smallest finite
    distances are equal (which one is taken is then numpy's argpartition's to say). A NaN counts as infinite."""
    m = 0
    value = np.empty(max(n, 1))
    index = np.empty(max(n, 1), dtype=np.int64)
    for g in range(len(starts) - 1):
        a, b = starts[g], starts[g + 1]
        if b - a <= n:
            for i in range(a, b):
                if math.isfinite(d[order[i]]):
                    out[m] = order[i]
                    m += 1
            continue
        k = 0  # value[:k]: the smallest so far, ascending (insertion into a sorted buffer of n)
        for i in range(a, b):
            v = d[order[i]]
            if v != v:
                v = math.inf
            if k == n and not v < value[n - 1]:
                continue
            j = k if k < n else n - 1
            while j > 0 and value[j - 1] > v:
                value[j] = value[j - 1]
                index[j] = index[j - 1]
                j -= 1
            value[j] = v
            index[j] = order[i]
            if k < n:
                k += 1
        threshold = value[n - 1]
        if math.isfinite(threshold):
            at_most = 0
            for i in range(a, b):
                if d[order[i]] <= threshold:
                    at_most += 1
            if at_most > n:
                return -1
        for j in range(n):
            if math.isfinite(value[j]):
                out[m] = index[j]
                m += 1
    return m


@dataclass(frozen=True)
class Decision:
    """A selected primitive and its subgoal, with the experiences that produced them."""

    kind: PrimitiveType
    subgoal: np.ndarray  # (6,)
    nearest: int  # the experience that chose the type
    used: np.ndarray  # indices of the experiences averaged into the subgoal, nearest first
    weights: np.ndarray  # their kernel weights (sum to 1)
    distances: np.ndarray  # their scaled distances


def decide(
    memory: PrimitiveMemory,
    query: np.ndarray,
    neighbours: int = 4,
    kernel_width: float = 4.0,
    progress: float | None = None,
    window: float | None = None,
    extra_scale: np.ndarray | None = None,
    rescale: Callable[[np.ndarray], np.ndarray] | None = None,
    candidates: int = 8,
) -> Decision:
    """Select a primitive for state `query` and generate its subgoal: one pass over the memory.

    With `progress` (the query's distance along the marked path) and `window`, only experiences
    that started within `window` of it along the path take part, when there are any (see
    `PrimitiveMemory.progress`). `extra_scale` multiplies the distances once more (the agent's
    own, per game, on top of the memory's scale factors).

    `rescale(indices)` (learning from practice) gives the distance multipliers of the `candidates`
    nearest experiences of each type; only those take part. With `candidates` >= `neighbours` and
    every multiplier 1 the decision is the one without it: the nearest experience and the
    neighbours of its type are all candidates."""
    d = memory.distances(query)
    if extra_scale is not None:
        d *= extra_scale
    if window is not None and progress is not None and memory.progress is not None:
        far = np.abs(memory.progress - progress) > window
        if not far.all():
            d[far] = np.inf
    if rescale is not None:
        cand = nearest_of_each_kind(memory, d, candidates)
        scaled = np.full(len(d), np.inf)
        scaled[cand] = d[cand] * rescale(cand)
        d = scaled
    sel = select_primitive(memory, query, d)
    used = nearest_of_kind(memory, d, sel.kind, neighbours)
    du = d[used]
    if not math.isfinite(du[-1]):
        keep = np.isfinite(du)
        used, du = used[keep], du[keep]
    w = kernel_weights(du, kernel_width)
    return Decision(sel.kind, w @ memory.subgoals[used], sel.nearest, used, w, du)
