"""The receptive fields' incremental update (Vijayakumar, D'Souza & Schaal 2005, section 3 and appendix),
for the fields of one or many models at once: the one path of `LWPR.update` and `update_models`.

The fields of every output learning a sample are gathered into one block of state rows (with their
distances to the sample); numpy's exp gives the activations; the compiled kernels (lwpr_kernel) update
each row reached, in place, the metric's step of the rows that take one after numpy's power (so those
numbers are numpy's); the block is written back only when every number in it is still finite. Each
row's numbers depend on its own field and sample only, so a model learning alone and the same model
learning among others end with the same numbers by construction.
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
    def of(cls, config: LWPRConfig, n_in: int, min_activation: float) -> Settings:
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
    owner: np.ndarray  # each row's fieldset
    homes: tuple[tuple[np.ndarray, ...], ...]  # the fieldsets' state, n_reg and trusted arrays
    starts: np.ndarray
    predictions: np.ndarray  # each fieldset's prediction at its sample from the trusted fields it updated
    top: list[float]  # each fieldset's largest activation (0 with no field) ...
    best: list[int]  # ... and its first field activated that much (-1 with no field)


def learn_fields(fieldsets: Sequence[ReceptiveFields], X: np.ndarray, y: np.ndarray,
                 activation: Callable[[np.ndarray], np.ndarray], st: Settings, default: float) -> Learned:
    """fieldsets[j] (distinct) learning (X[j], y[j]) in normalised units; `default` is the prediction where
    no updated field is trusted. Raises `FieldsDiverged` for the first fieldset that would not stay finite.
    (An overflow shows as a non-finite number, and then nothing is written: the kernels do not warn.)"""
    homes = (tuple([f.state for f in fieldsets]), tuple([f.n_reg for f in fieldsets]),
             tuple([f.trusted for f in fieldsets]))
    state, n_reg, trusted, owner, starts, q = kernel.gather(*homes, np.array([f.count for f in fieldsets]), X,
                                                            st.columns)
    w = activation(q.copy())
    predictions, pending, s, errors, steps = kernel.update_regression(state, n_reg, trusted, owner, X, y, w,
                                                                      st.params, st.columns)
    if steps:  # fields with enough data for a step of their metric (a young model's have none)
        # min(1, ratio^4) is min(1, min(ratio, 2)^4): the same numbers, and no overflow
        ratio4 = np.minimum(errors[:, 3], 2.0) ** 4
        kernel.update_metric(state, n_reg, owner, X, w, q, predictions, pending, s, errors, ratio4, st.params,
                             st.columns)
    mean, bad, top, best = kernel.summarise(state, predictions, w, trusted, starts, st.params[kernel.MIN_W], default)
    if bad.any():
        raise FieldsDiverged(int(bad.argmax()))
    return Learned(state, n_reg, trusted, w, owner, homes, starts, mean, top.tolist(), best.tolist())


def commit(learned: Learned, fieldsets: Sequence[ReceptiveFields], st: Settings) -> None:
    """Write each fieldset's updated rows back (the rows not reached are as they were)."""
    kernel.write_back(learned.state, learned.n_reg, learned.trusted, learned.starts, *learned.homes)
    reached = np.flatnonzero(learned.w > st.params[kernel.MIN_W])
    starts = learned.starts.tolist()
    changed: dict[int, list[int]] = {}
    for row, j in zip(reached.tolist(), learned.owner[reached].tolist()):
        changed.setdefault(j, []).append(row - starts[j])
    for j, rows in changed.items():
        fieldsets[j].changed(rows)
