"""Primitive selection: the type of the nearest stored experience (a nearest-neighbour classifier)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..segmentation.primitives import PrimitiveType
from .memory import PrimitiveMemory


@dataclass(frozen=True)
class Selection:
    kind: PrimitiveType
    nearest: int  # index of the nearest experience in memory
    distance: float


def select_primitive(memory: PrimitiveMemory, query: np.ndarray, distances: np.ndarray | None = None) -> Selection:
    """The type of the stored experience nearest to `query` (6-D state) under the scaled metric."""
    d = memory.distances(query) if distances is None else distances
    i = int(d.argmin())
    return Selection(memory.kind_of(i), i, float(d[i]))
