"""Many LWPR models at once: each learns its own sample, or predicts at its own input, in one pass.

Learning from practice keeps one small model per stored experience and, at every decision, asks a
dozen of them for Q and updates the four it used: one model at a time, numpy's per-call overhead
is nearly all of the cost. Here the receptive fields of all the models are gathered into one
block and go through the same compiled row-by-row update as `LWPR.update` (lwpr_update.learn_fields):
`update_models` gives exactly the numbers of updating the models one after the other.
`predict_models` stacks the models with the same number of fields into one product whose slices are
the products `LWPR.predict` makes: its predictions are `LWPR.predict`'s, bit for bit.

The models must be distinct, have one output and share one config (as a Q function's models do).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .lwpr import LWPR, LWPRDivergedError
from .lwpr_fields import fold_predictors
from .lwpr_update import FieldsDiverged


class ModelDivergedError(LWPRDivergedError):
    """`LWPRDivergedError` naming the model (its position in the list) whose update diverged."""

    def __init__(self, message: str, model: int) -> None:
        super().__init__(message)
        self.model = model


def _check(models: Sequence[LWPR], X: np.ndarray, what: str) -> np.ndarray:
    first = models[0]
    settings = first._settings  # one object per (config, n_in) while lwpr._bound keeps it: the quick test
    if any(m._settings is not settings or m.n_out != 1 for m in models) and any(
            m.n_out != 1 or m.n_in != first.n_in or (m.config is not first.config and m.config != first.config)
            for m in models):
        raise ValueError("models learned or asked together must have one output and share one config")
    X = np.asarray(X, dtype=np.float64)
    if X.shape != (len(models), first.n_in):
        raise ValueError(f"LWPR {what} must have shape ({len(models)}, {first.n_in}), got {X.shape}")
    if not np.isfinite(X).all():
        raise ValueError(f"LWPR {what} must be finite")
    return X / first._norm_in if first._scaled_in else X


def update_models(models: Sequence[LWPR], X: np.ndarray, y: np.ndarray) -> None:
    """models[j] learns (X[j], y[j]) for every j, as `models[j].update(X[j], y[j])` would. When any update
    would make a model non-finite, `ModelDivergedError` names the first such model and no model changes."""
    if not models:
        return
    if len({id(m) for m in models}) != len(models):
        raise ValueError("each model may learn only one sample per update_models call")
    first = models[0]
    Xn = _check(models, X, "inputs")
    y = np.asarray(y, dtype=np.float64)
    if y.shape != (len(models),) or not np.isfinite(y).all():
        raise ValueError(f"LWPR targets must be {len(models)} finite numbers, got shape {y.shape}")
    try:  # the one path of LWPR.update, for the fields of all the models at once
        first.learn_fields([m._fields[0] for m in models], Xn, y / first._norm_out)
    except FieldsDiverged as exc:
        j = exc.index
        raise ModelDivergedError(
            f"LWPR update diverged at x={Xn[j].tolist()}, y={float(y[j])}: it would make the model non-finite; "
            "no model was changed (try a smaller init_alpha or normalised data)", j) from None
    for model in models:
        model.n_updates += 1


def predict_models(models: Sequence[LWPR], X: np.ndarray) -> np.ndarray:
    """models[j]'s prediction at X[j] for every j (shape (len(models),)): exactly `LWPR.predict`'s numbers.

    Models with the same number F of trusted fields go through one stacked product: each slice is the
    matrix-vector product, and the dot product, that `LWPR.predict` makes for its one model (the same
    BLAS calls on the same shapes), and the sums run along each model's own row."""
    if not models:
        return np.zeros(0)
    first = models[0]
    Xn = _check(models, X, "inputs")
    predictors = fold_predictors([m._fields[0] for m in models], first._diag_only)
    out = np.full(len(models), first._default)
    by_count: dict[int, list[int]] = {}
    for j, p in enumerate(predictors):
        if p.fields:
            by_count.setdefault(p.fields, []).append(j)
    if not by_count:
        return out
    z = predictors[0].features(Xn)
    for F, js in by_count.items():
        r = np.matmul(np.stack([predictors[j].matrix for j in js]), z[js][:, :, None])  # (g, 2F, 1)
        w = first._activation_of_half_q(r[:, :F, 0])  # each field's -q/2 ...
        w *= w > first._cutoff
        total = np.add.reduce(w, axis=1)
        local = np.matmul(w[:, None, :], r[:, F:])[:, 0, 0]  # ... and its local prediction
        covered = total > 0
        out[np.asarray(js)[covered]] = local[covered] / total[covered] * first._norm_out
    return out

