"""Many LWPR models at once: each learns its own sample, or predicts at its own input, in one pass.

Learning from practice keeps one small model per stored experience and, at every decision, asks a
dozen of them for Q and updates the four it used: one model at a time, numpy's per-call overhead
is nearly all of the cost. Here the receptive fields of all the models are gathered into one
block and go through the same compiled row-by-row update as `LWPR.update` (update.learn_fields):
`update_models` gives exactly the numbers of updating the models one after the other.
`predict_models` lays the models' folded fields end to end and runs the compiled loop `LWPR.predict`
runs for one model (predict.predict_rows): its predictions are `LWPR.predict`'s, bit for bit.

The models must be distinct, have one output and share one config (as a Q function's models do).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .fields import fold_predictors
from .model import LWPR, LWPRDivergedError
from .predict import predict_rows
from .update import FieldsDiverged


class ModelDivergedError(LWPRDivergedError):
    """`LWPRDivergedError` naming the model (its position in the list) whose update diverged."""

    def __init__(self, message: str, model: int) -> None:
        super().__init__(message)
        self.model = model


def _check(models: Sequence[LWPR], X: np.ndarray, what: str) -> np.ndarray:
    first = models[0]
    settings = first._settings  # one object per (config, n_in) while model._bound keeps it: the quick test
    if any(m._settings is not settings or m.n_out != 1 for m in models) and any(
        m.n_out != 1 or m.n_in != first.n_in or (m.config is not first.config and m.config != first.config)
        for m in models
    ):
        raise ValueError("models learned or asked together must have one output and share one config")
    X = np.asarray(X, dtype=np.float64)
    if X.shape != (len(models), first.n_in):
        raise ValueError(f"LWPR {what} must have shape ({len(models)}, {first.n_in}), got {X.shape}")
    if not np.isfinite(X).all():
        raise ValueError(f"LWPR {what} must be finite")
    return X / first._norm_in if first._scaled_in else X


def update_models(models: Sequence[LWPR], X: np.ndarray, y: np.ndarray, validate: bool = True) -> None:
    """models[j] learns (X[j], y[j]) for every j, as `models[j].update(X[j], y[j])` would. When any update
    would make a model non-finite, `ModelDivergedError` names the first such model and no model changes.
    validate=False: the caller vouches that the models are distinct, have one output and share one config,
    and that X (len(models), n_in) and y (len(models),) are float arrays (learning from practice, on its own
    models); they must still be finite (a ValueError says so, and no model changes)."""
    if not models:
        return
    first = models[0]
    if validate:
        if len({id(m) for m in models}) != len(models):
            raise ValueError("each model may learn only one sample per update_models call")
        Xn = _check(models, X, "inputs")
        y = np.asarray(y, dtype=np.float64)
        if y.shape != (len(models),) or not np.isfinite(y).all():
            raise ValueError(f"LWPR targets must be {len(models)} finite numbers, got shape {y.shape}")
    else:
        if not (np.isfinite(X).all() and np.isfinite(y).all()):
            raise ValueError("LWPR inputs and targets must be finite")
        Xn = X / first._norm_in if first._scaled_in else X
    try:  # the one path of LWPR.update, for the fields of all the models at once
        first.learn_fields([m._fields[0] for m in models], Xn, y / first._norm_out)
    except FieldsDiverged as exc:
        j = exc.index
        raise ModelDivergedError(
            f"LWPR update diverged at x={Xn[j].tolist()}, y={float(y[j])}: it would make the model non-finite; "
            "no model was changed (try a smaller init_alpha or normalised data)",
            j,
        ) from None
    for model in models:
        model.n_updates += 1


def predict_models(models: Sequence[LWPR], X: np.ndarray) -> np.ndarray:
    """models[j]'s prediction at X[j] for every j (shape (len(models),)): exactly `LWPR.predict`'s numbers.

    The folded fields of every model that has trusted ones are laid end to end in one matrix and
    go through `predict.predict_rows`, the loop `LWPR.predict` runs for its one model."""
    if not models:
        return np.zeros(0)
    first = models[0]
    Xn = _check(models, X, "inputs")
    predictors = fold_predictors([m._fields[0] for m in models], first._diag_only)
    out = np.full(len(models), first._default)
    asked = [j for j, p in enumerate(predictors) if p.fields]
    if not asked:
        return out
    counts = np.array([predictors[j].fields for j in asked], dtype=np.int64)
    starts = np.zeros(len(asked), dtype=np.int64)
    np.cumsum(2 * counts[:-1], out=starts[1:])
    matrix = np.concatenate([predictors[j].matrix for j in asked])
    q, top = np.empty(len(asked)), np.empty(len(asked))
    predict_rows(
        matrix,
        starts,
        counts,
        Xn[asked],
        first._diag_only,
        first._gaussian,
        first._cutoff,
        first._default,
        first._norm_out,
        q,
        top,
    )
    out[asked] = q
    return out
