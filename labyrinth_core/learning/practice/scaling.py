"""Q values to distance multipliers: the paper's Eq. 3 (version 1) and Eq. 4 (version 2)."""

from __future__ import annotations

import numpy as np

from .config import PracticeLearnerConfig

# exp() of more than this would overflow a float64 distance; a multiplier of e^300 already puts an
# experience out of every lookup.
_MAX_EXPONENT = 300.0


def distance_scale(q: np.ndarray, cfg: PracticeLearnerConfig) -> np.ndarray:
    """The factor each experience's distance is multiplied by, given its Q at the query."""
    q = np.asarray(q, dtype=float)
    if cfg.scale == "v1":
        return cfg.c / np.maximum(q, cfg.v1_floor * cfg.c)
    # np.clip's numbers (a NaN stays NaN) without its wrapper's cost
    return np.exp(np.minimum(np.maximum((cfg.c - q) / cfg.beta, -_MAX_EXPONENT), _MAX_EXPONENT))
