"""The receptive fields' incremental update (Vijayakumar, D'Souza & Schaal 2005, section 3 and appendix),
for the fields of one or many models at once: the one path of `LWPR.update` and `update_models`.

The distances of every field of every output learning a sample are computed in place; numpy's exp gives
the activations; the rows the sample reaches are copied into one block, which the compiled kernels
(kernel) update in place, the metric's step of the rows that take one after numpy's power (so those
numbers are numpy's); the block is written back only when every number in it is still finite. Each
row's numbers depend on its own field and sample only, so a model learning alone and the same model
learning among others end with the same numbers by construction.
`Settings` holds the config's numbers as plain floats: no pydantic access on the hot path.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from . import kernel
from .config import LWPRConfig
from .fields import ReceptiveFields, _layout


@dataclass(frozen=True)
class Settings:
    init_lambda: float
    init_S2: float
    params: np.ndarray  # the config's numbers as the kernels take them (kernel.KernelParams.array())
    columns: np.ndarray  # where the kernels' named arrays start in a state row (kernel.NAMES)

    @classmethod
    def of(cls, config: LWPRConfig, n_in: int, min_activation: float) -> Settings:
        trust_after = config.trust_after if config.trust_after is not None else 2.0 * n_in
        # the penalty is divided by n_in, as the reference does
        params = kernel.KernelParams(
            min_w=min_activation,
            gaussian=config.kernel == "gaussian",
            diag_only=config.diag_only,
            penalty=config.penalty / n_in,
            meta=config.meta,
            meta_rate=config.meta_rate,
            update_D=config.update_D,
            add_threshold=config.add_threshold,
            init_lambda=config.init_lambda,
            final_lambda=config.final_lambda,
            tau_lambda=config.tau_lambda,
            init_S2=config.init_S2,
            trust_after=trust_after,
        ).array()
        layout = _layout(n_in)[0]
        columns = np.array([layout[name][0] for name in kernel.NAMES], dtype=np.int64)
        columns.setflags(write=False)
        return cls(config.init_lambda, config.init_S2, params, columns)


class FieldsDiverged(Exception):
    """Learning would leave a non-finite number in `fieldsets[index]` (nothing was written back)."""

    def __init__(self, index: int) -> None:
        super().__init__(index)
        self.index = index


@dataclass
class Learned:
    """What an update did: each fieldset's rows its sample reached (row i of the block is row local[i] of
    fieldsets[owner[i]]; fieldsets[j]'s activations are w[starts[j]:starts[j + 1]])."""

    owner: np.ndarray
    local: np.ndarray
    w: np.ndarray  # every row's activation at its sample, reached or not
    starts: np.ndarray
    predictions: np.ndarray  # each fieldset's prediction at its sample from the trusted fields it updated
    top: list[float]  # each fieldset's largest activation (0 with no field) ...
    best: list[int]  # ... and its first field activated that much (-1 with no field)


def learn_fields(
    fieldsets: Sequence[ReceptiveFields],
    X: np.ndarray,
    y: np.ndarray,
    activation: Callable[[np.ndarray], np.ndarray],
    st: Settings,
    default: float,
) -> Learned:
    """fieldsets[j] (distinct) learning (X[j], y[j]) in normalised units; `default` is the prediction where
    no updated field is trusted. Raises `FieldsDiverged` for the first fieldset that would not stay finite, and
    then writes nothing. (An overflow shows as a non-finite number: the kernels do not warn.) Only the rows a
    sample reaches (activated above MIN_W) are copied out and written back: the others do not change. The
    fieldsets' `changed` is `commit`'s to call."""
    homes = (
        tuple([f.state for f in fieldsets]),
        tuple([f.n_reg for f in fieldsets]),
        tuple([f.trusted for f in fieldsets]),
    )
    q, starts = kernel.distances(homes[0], np.array([f.count for f in fieldsets], dtype=np.int64), X, st.columns)
    w = activation(q.copy())
    (state, n_reg, trusted, owner, local, top, best, w_block, q_block, predictions, pending, s, errors, steps) = (
        kernel.learn_reached(*homes, starts, w, q, X, y, st.params, st.columns)
    )
    # min(1, ratio^4) is min(1, min(ratio, 2)^4): the same numbers, and no overflow
    ratio4 = np.minimum(errors[:, 3], 2.0) ** 4 if steps else _NONE  # numpy's power, between the kernels
    mean, bad = kernel.finish_block(
        state,
        n_reg,
        trusted,
        owner,
        local,
        X,
        w_block,
        q_block,
        predictions,
        pending,
        s,
        errors,
        ratio4,
        steps,
        st.params,
        st.columns,
        len(fieldsets),
        default,
        *homes,
    )
    if bad.any():
        raise FieldsDiverged(int(bad.argmax()))
    return Learned(owner, local, w, starts, mean, top.tolist(), best.tolist())


_NONE = np.zeros(0)


def commit(learned: Learned, fieldsets: Sequence[ReceptiveFields]) -> None:
    """Tell each fieldset which of its rows changed (`learn_fields` wrote them)."""
    owner, local = learned.owner.tolist(), learned.local.tolist()
    a = 0
    while a < len(owner):  # the block's rows come owner by owner
        j = owner[a]
        z = a + 1
        while z < len(owner) and owner[z] == j:
            z += 1
        fieldsets[j].changed(local[a:z])
        a = z
