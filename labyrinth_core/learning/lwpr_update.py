"""The receptive fields' incremental update (Vijayakumar, D'Souza & Schaal 2005, section 3 and appendix),
for the fields of one or many models at once: the one path of `LWPR.update` and `update_models`.

The fields of every output learning a sample are gathered into one block of state rows; the compiled
kernels (lwpr_kernel) update each row reached, in place, in two halves with numpy's exp and power
between them (so their numbers are numpy's); the caller writes the block back only when every number
in it is still finite. Each row's numbers depend on its own field and sample only, so a model learning
alone and the same model learning among others end with the same numbers by construction.
`Settings` holds the config's numbers as plain floats: no pydantic access on the hot path.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from . import lwpr_kernel as kernel
from .lwpr_config import LWPRConfig
from .lwpr_fields import ReceptiveFields, _layout


@dataclass(frozen=True)
class Settings:
    init_lambda: float
    init_S2: float
    params: np.ndarray  # the config's numbers as the kernels take them (lwpr_kernel's MIN_W, GAUSSIAN, ...)
    columns: np.ndarray  # where the kernels' named arrays start in a state row (lwpr_kernel.NAMES)

    @classmethod
    def of(cls, config: LWPRConfig, n_in: int, min_activation: float) -> "Settings":
        trust_after = config.trust_after if config.trust_after is not None else 2.0 * n_in
        # the penalty is divided by n_in, as the reference does
        params = np.array([min_activation, config.kernel == "gaussian", config.diag_only, config.penalty / n_in,
                           config.meta, config.meta_rate, config.update_D, config.add_threshold, config.init_lambda,
                           config.final_lambda, config.tau_lambda, config.init_S2, trust_after], dtype=np.float64)
        layout = _layout(n_in)[0]
        columns = np.array([layout[name][0] for name in kernel.NAMES], dtype=np.int64)
        for shared in (params, columns):
            shared.setflags(write=False)
        return cls(config.init_lambda, config.init_S2, params, columns)


class FieldsDiverged(Exception):
    """Learning would leave a non-finite number in `fieldsets[index]` (nothing was written back)."""

    def __init__(self, index: int) -> None:
        super().__init__(index)
        self.index = index


@dataclass
class Learned:
    """The updated block of every fieldset's rows (fieldsets[j] owns rows starts[j]:starts[j + 1]),
    not yet written back."""

    state: np.ndarray
    n_reg: np.ndarray
    trusted: np.ndarray
    w: np.ndarray  # each row's activation at its sample
    starts: list[int]
    predictions: np.ndarray  # each fieldset's prediction at its sample from the trusted fields it updated


def learn_fields(fieldsets: Sequence[ReceptiveFields], X: np.ndarray, y: np.ndarray,
                 activation: Callable[[np.ndarray], np.ndarray], st: Settings, default: float) -> Learned:
    """fieldsets[j] (distinct) learning (X[j], y[j]) in normalised units; `default` is the prediction where
    no updated field is trusted. Raises `FieldsDiverged` for the first fieldset that would not stay finite."""
    starts = [0]
    for f in fieldsets:
        starts.append(starts[-1] + f.count)
    if len(fieldsets) == 1:
        c = fieldsets[0].count
        state, n_reg = fieldsets[0].state[:c].copy(), fieldsets[0].n_reg[:c].copy()
        trusted = fieldsets[0].trusted[:c].copy()
        owner = np.zeros(c, dtype=np.int64)
    else:
        state = np.concatenate([f.state[: f.count] for f in fieldsets])
        n_reg = np.concatenate([f.n_reg[: f.count] for f in fieldsets])
        trusted = np.concatenate([f.trusted[: f.count] for f in fieldsets])
        owner = np.repeat(np.arange(len(fieldsets)), np.diff(starts))
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        # an overflow shows as a non-finite result, and then nothing is written: no warning on the way
        q = kernel.distances(state, owner, X, st.columns)
        w = activation(q.copy())
        s, errors = kernel.update_regression(state, n_reg, trusted, owner, X, y, w, st.params, st.columns)
        ratio4 = errors[:, 3] ** 4
        predictions = kernel.update_metric(state, n_reg, owner, X, w, q, s, errors, ratio4, st.params, st.columns)
        total, weighted, bad = kernel.summarise(state, predictions, w, trusted, owner, len(fieldsets),
                                                st.params[kernel.MIN_W])
        mean = np.where(total > 0, weighted / np.where(total > 0, total, 1.0), default)
    bad |= ~np.isfinite(mean)
    if bad.any():
        raise FieldsDiverged(int(np.flatnonzero(bad)[0]))
    return Learned(state, n_reg, trusted, w, starts, mean)


def commit(learned: Learned, fieldsets: Sequence[ReceptiveFields], st: Settings) -> None:
    """Write each fieldset's updated rows back (the rows not reached are as they were)."""
    for j, f in enumerate(fieldsets):
        a, z = learned.starts[j], learned.starts[j + 1]
        reached = np.flatnonzero(learned.w[a:z] > st.params[kernel.MIN_W])
        if len(reached):
            f.commit(learned.state[a:z], learned.n_reg[a:z], learned.trusted[a:z], reached)
