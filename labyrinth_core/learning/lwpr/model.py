"""Locally Weighted Projection Regression: Vijayakumar, D'Souza & Schaal (2005), "Incremental Online
Learning in High Dimensions", Neural Computation 17.

An incremental, one-sample-at-a-time regressor: a set of receptive fields, each a Gaussian
activation around a centre with its own learned distance metric and a local linear model built
by incremental partial least squares. The prediction is the activation-weighted mean of the
trusted fields' local predictions. Each output has its own set of fields (`n_out` independent
learners sharing the input), as in the reference.

Where no field predicts (nothing learned nearby yet, or the fields there have seen too few samples
to be trusted), the model returns `config.default`: learning from practice sets it to the initial
value C of a Q function, so that a query predicts C until that region has been updated enough.
`predict_with_activation` also returns the largest activation at x, a cheap measure of how well
the region is covered.

`update` and `predict` check their input (ValueError, model unchanged); an update that would leave
a non-finite number in the model raises `LWPRDivergedError` and leaves the model as it was.
`to_dict`/`from_dict` carry the whole state as plain lists (JSON-ready, no pickle), exactly.
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np

from ...errors import LabyrinthError
from .config import LWPRConfig
from .fields import ReceptiveFields
from .predict import predict_rows
from .update import FieldsDiverged, Settings, commit, learn_fields

FORMAT = "labyrinth-lwpr/1"
UPDATE_MIN_ACTIVATION = 0.001  # fields activated at most this much are not updated (the reference's constant)
_ZERO = np.zeros(1, dtype=np.int64)  # one model's rows start at 0


class LWPRDivergedError(LabyrinthError):
    """An update would have made the model non-finite; the model was left as it was before it."""


@functools.lru_cache(maxsize=64)
def _bound(config: LWPRConfig, n: int) -> dict[str, Any]:
    """A model's settings as plain numbers and arrays (shared, read-only, by every model of this config:
    learning from practice makes hundreds)."""
    norm_in = np.array(config.per_input("norm_in", n))
    init_M, init_alpha = np.diag(np.sqrt(config.per_input("init_D", n))), np.full((n, n), config.init_alpha)
    for shared in (norm_in, init_M, init_alpha):
        shared.setflags(write=False)
    return {
        "_settings": Settings.of(config, n, UPDATE_MIN_ACTIVATION),
        "_norm_in": norm_in,
        "_scaled_in": bool((norm_in != 1.0).any()),
        "_norm_out": config.norm_out,
        "_default": config.default,
        "_cutoff": config.predict_cutoff,
        "_gaussian": config.kernel == "gaussian",
        "_diag_only": config.diag_only,
        "_w_gen": config.w_gen,
        "_w_prune": config.w_prune,
        "_init_M": init_M,
        "_init_alpha": init_alpha,
        "_init_n_reg": min(config.init_n_reg, n),
    }


class LWPR:
    """An incremental LWPR model from `n_in` inputs to `n_out` outputs."""

    def __init__(self, n_in: int, n_out: int = 1, config: LWPRConfig | None = None) -> None:
        if n_in < 1 or n_out < 1:
            raise ValueError(f"LWPR needs at least one input and one output, got n_in={n_in}, n_out={n_out}")
        self.n_in = n_in
        self.n_out = n_out
        self.config = config or LWPRConfig()
        self.n_updates = 0
        self._fields = [ReceptiveFields(n_in) for _ in range(n_out)]
        self._bind(self.config)

    def _bind(self, config: LWPRConfig) -> None:
        """Copy the settings into plain numbers and arrays: nothing on the hot paths reads pydantic."""
        self.__dict__.update(_bound(config, self.n_in))

    @property
    def n_rfs(self) -> int:
        """Receptive fields, over all outputs."""
        return sum(f.count for f in self._fields)

    def rfs_per_output(self) -> list[int]:
        return [f.count for f in self._fields]

    # --- input checks ------------------------------------------------------------------------
    def _input(self, x: Any) -> np.ndarray:
        x = np.asarray(x, dtype=np.float64)
        if x.shape != (self.n_in,):
            raise ValueError(f"LWPR input must have shape ({self.n_in},), got {x.shape}")
        if not np.isfinite(x).all():
            raise ValueError(f"LWPR input must be finite, got {x.tolist()}")
        return x / self._norm_in if self._scaled_in else x

    def _output(self, y: Any) -> np.ndarray:
        y = np.asarray(y, dtype=np.float64).reshape(-1) if np.ndim(y) else np.array([float(y)])
        if y.shape != (self.n_out,):
            raise ValueError(f"LWPR target must have {self.n_out} value(s), got shape {np.shape(y)}")
        if not np.isfinite(y).all():
            raise ValueError(f"LWPR target must be finite, got {y.tolist()}")
        return y / self._norm_out

    # --- activation ----------------------------------------------------------------------------
    def _activation(self, q: np.ndarray) -> np.ndarray:
        """w(q), overwriting q (the hot path allocates nothing it need not)."""
        if self._gaussian:
            q *= -0.5
            return np.exp(q, out=q)
        return np.square(np.maximum(1.0 - 0.25 * q, 0.0))

    def _activation_of_half_q(self, half_q: np.ndarray) -> np.ndarray:
        """w from -q/2, as the predictor gives it (overwriting it)."""
        if self._gaussian:
            return np.exp(half_q, out=half_q)
        half_q *= 0.5
        half_q += 1.0
        np.maximum(half_q, 0.0, out=half_q)
        return np.square(half_q, out=half_q)

    # --- learning ------------------------------------------------------------------------------
    def update(self, x: Any, y: Any) -> np.ndarray:
        """Learn one sample; returns the model's prediction at x from the fields it updated (as the reference)."""
        xn, yn = self._input(x), self._output(y)
        try:
            predictions = self.learn_fields(self._fields, np.repeat(xn[None], self.n_out, axis=0), yn)
        except FieldsDiverged:
            raise LWPRDivergedError(
                f"LWPR update diverged at x={np.asarray(x).tolist()}, y={np.asarray(y).tolist()}: it would make "
                "the model non-finite; the model is unchanged (try a smaller init_alpha or normalised data)"
            ) from None
        self.n_updates += 1
        return predictions * self._norm_out

    def learn_fields(self, fieldsets: list[ReceptiveFields], X: np.ndarray, y: np.ndarray) -> np.ndarray:
        """fieldsets[j] (this model's outputs, or the one output of each of several models of this config)
        learns (X[j], y[j]), in normalised units, then gains or loses a field; returns each one's prediction
        from the fields it updated. `FieldsDiverged` names the first that would not stay finite: then none
        changes."""
        learned = learn_fields(fieldsets, X, y, self._activation, self._settings, self._default / self._norm_out)
        commit(learned, fieldsets)
        never_prunes = self._w_prune >= 1.0
        for j, fields in enumerate(fieldsets):
            if never_prunes and learned.top[j] > self._w_gen:
                continue  # a field covers the sample and none is pruned: `_add_or_prune` would do nothing
            a, z = learned.starts[j], learned.starts[j + 1]
            self._add_or_prune(fields, learned.w[a:z], learned.top[j], learned.best[j], X[j], float(y[j]))
        return learned.predictions

    def _add_or_prune(
        self, fields: ReceptiveFields, w: np.ndarray, top: float, best: int, x: np.ndarray, y: float
    ) -> None:
        """A new field where no field is activated above w_gen; else drop one of two that overlap above w_prune.
        `top` is the largest of the activations w, at field `best` (the first, -1 with no field)."""
        if top <= self._w_gen:
            if best >= 0 and top > 0.1 * self._w_gen and fields.trusted[best]:
                # near a trusted field: start from its metric, rates and mean output
                fields.add(
                    x,
                    float(fields.beta0[best]),
                    fields.M[best].copy(),
                    fields.alpha[best].copy(),
                    int(fields.n_reg[best]),
                    self._settings.init_lambda,
                    self._settings.init_S2,
                )
            else:
                fields.add(
                    x,
                    y,
                    self._init_M,
                    self._init_alpha,
                    self._init_n_reg,
                    self._settings.init_lambda,
                    self._settings.init_S2,
                )
            return
        if len(w) < 2 or self._w_prune >= 1.0:  # an activation is at most 1: w_prune = 1 never prunes
            return
        second, first = np.argsort(w)[-2:]
        if w[second] > self._w_prune:
            # the larger leave-one-out error goes; one with no error statistics yet counts as the worse
            drop = first if fields.error(int(first)) > fields.error(int(second)) else second
            fields.remove(int(drop))

    # --- prediction ----------------------------------------------------------------------------
    def predict_with_activation(self, x: Any) -> tuple[np.ndarray, float]:
        """The prediction at x (one value per output) and the largest activation of a field that predicts
        there (0 where the prediction is `config.default`)."""
        return self._predict(self._input(x))

    def predict(self, x: Any) -> np.ndarray:
        """The prediction at x: one value per output (`config.default` where no trusted field covers x)."""
        return self._predict(self._input(x))[0]

    def _predict(self, xn: np.ndarray) -> tuple[np.ndarray, float]:
        """Through the loop `batch.predict_models` takes too, so the two agree to the bit."""
        out = np.empty(self.n_out)
        top = np.zeros(self.n_out)
        X = xn[None, :]
        for i, fields in enumerate(self._fields):
            p = fields.predictor(self._diag_only)
            if not p.fields:
                out[i] = self._default
                continue
            predict_rows(
                p.matrix,
                _ZERO,
                np.array([p.fields]),
                X,
                self._diag_only,
                self._gaussian,
                self._cutoff,
                self._default,
                self._norm_out,
                out[i : i + 1],
                top[i : i + 1],
            )
        return out, float(top.max())

    def predict_many(self, X: Any) -> np.ndarray:
        """Predictions at each row of X, shape (m, n_out), vectorised over the rows."""
        X = np.asarray(X, dtype=np.float64)
        if X.ndim != 2 or X.shape[1] != self.n_in:
            raise ValueError(f"LWPR inputs must have shape (m, {self.n_in}), got {X.shape}")
        if not np.isfinite(X).all():
            raise ValueError("LWPR inputs must be finite")
        Xn = X / self._norm_in
        out = np.full((len(X), self.n_out), self._default)
        for i, fields in enumerate(self._fields):
            half_q, values = fields.predictor(self._diag_only).evaluate_many(Xn)
            w = self._activation_of_half_q(half_q)
            w *= w > self._cutoff
            total = w.sum(axis=1)
            covered = total > 0
            out[covered, i] = (w * values).sum(axis=1)[covered] / total[covered] * self._norm_out
        return out

    # --- serialisation -------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """The whole model as plain numbers and lists (JSON-ready); `from_dict` rebuilds it exactly."""
        return {
            "format": FORMAT,
            "n_in": self.n_in,
            "n_out": self.n_out,
            "n_updates": self.n_updates,
            "config": self.config.model_dump(mode="json"),
            "outputs": [f.to_dict() for f in self._fields],
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> LWPR:
        if data.get("format") != FORMAT:
            raise ValueError(f"not an LWPR state of format {FORMAT!r}: {data.get('format')!r}")
        missing = {"n_in", "n_out", "n_updates", "config", "outputs"} - set(data)
        if missing:
            raise ValueError(f"LWPR state lacks {sorted(missing)}")
        config = LWPRConfig.model_validate(data["config"])
        model = cls(int(data["n_in"]), int(data["n_out"]), config)
        if len(data["outputs"]) != model.n_out:
            raise ValueError(f"LWPR state has {len(data['outputs'])} outputs, expected {model.n_out}")
        model._fields = [ReceptiveFields.from_dict(model.n_in, out) for out in data["outputs"]]
        model.n_updates = int(data["n_updates"])
        return model
