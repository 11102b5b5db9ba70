"""The predictors of many one-output LWPR models of one config, kept folded in one matrix.

Learning from practice asks a few dozen of its models for Q at every decision and changes four.
`batch.predict_models` gathers the asked models' folded fields into a new matrix on every call;
here each model's folded fields (its `Predictor` matrix, predict.fold_fields_into: the rows
fields.fold_predictors makes) keep a slot of rows in one matrix, refolded only after the model
changed, and a prediction is one call of the compiled loop `LWPR.predict` runs
(predict.predict_rows) on slots picked by index: the same matrix rows and the same loop, so
the same numbers, bit for bit.

A model is named by a key (a non-negative integer: learning from practice uses the experience's
index). A slot that outgrows its room moves to the end; when the end is reached, the slots are
compacted to the front if that leaves the matrix at most half full, else the matrix doubles.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from .fields import _layout
from .model import LWPR
from .predict import FOLD_NAMES, fold_fields_into, predict_keys_bounded, predict_rows


class PredictorPool:
    """The folded fields of the models that share `prototype`'s config, each in its own slot of rows."""

    def __init__(self, prototype: LWPR) -> None:
        if prototype.n_out != 1:
            raise ValueError("a predictor pool holds one-output models")
        p = prototype
        self._diag_only, self._gaussian, self._cutoff = p._diag_only, p._gaussian, p._cutoff
        self._default, self._norm_out = p._default, p._norm_out
        self._norm_in = p._norm_in if p._scaled_in else None
        n = self._n = p.n_in
        layout = _layout(n)[0]
        self._columns = np.array([layout[name][0] for name in FOLD_NAMES], dtype=np.int64)
        self._matrix = np.zeros((256, (n if p._diag_only else n * n) + n + 1))
        self._end = 0  # the matrix's rows in use up to here (live slots and the rows moves left behind)
        self.compactions = 0
        self._start = np.zeros(0, dtype=np.int64)  # per key: its slot's first row,
        self._fields = np.zeros(0, dtype=np.int64)  # its trusted fields (its slot holds 2 rows per field),
        self._room = np.zeros(0, dtype=np.int64)  # and the rows its slot may hold
        self._stale: set[int] = set()

    def changed(self, keys: list[int]) -> None:
        """These models were created or learned: refold them before they next predict."""
        top = max(keys, default=-1) + 1
        if top > len(self._start):
            grow = max(top, 2 * len(self._start)) - len(self._start)
            for name in ("_start", "_fields", "_room"):
                setattr(self, name, np.concatenate([getattr(self, name), np.zeros(grow, dtype=np.int64)]))
        self._stale.update(keys)

    def predict(self, models: Mapping[int, LWPR], keys: np.ndarray, X: np.ndarray) -> np.ndarray:
        """models[keys[j]]'s prediction at X[j] for every j: `LWPR.predict`'s numbers. Every key must have
        been passed to `changed` once."""
        X = np.asarray(X, dtype=np.float64)
        if not np.isfinite(X).all():
            raise ValueError("LWPR inputs must be finite")
        X = self._ready(models, keys, X)
        out, top = np.empty(len(keys)), np.empty(len(keys))
        predict_rows(
            self._matrix,
            self._start[keys],
            self._fields[keys],
            X,
            self._diag_only,
            self._gaussian,
            self._cutoff,
            self._default,
            self._norm_out,
            out,
            top,
        )
        return out

    def predict_bounded(
        self, models: Mapping[int, LWPR], keys: np.ndarray, X: np.ndarray, lo: np.ndarray, hi: np.ndarray
    ) -> np.ndarray:
        """`predict`'s numbers, each held within [lo[key], hi[key]] (NaN stays NaN), in one compiled call; a key
        that was never passed to `changed`, or is past `lo`, gives the models' default. Keys index `lo` and `hi`."""
        X = self._ready(models, keys, np.asarray(X, dtype=np.float64))
        out = np.empty(len(keys))
        if not predict_keys_bounded(
            self._matrix,
            self._start,
            self._fields,
            keys,
            X,
            self._diag_only,
            self._gaussian,
            self._cutoff,
            self._default,
            self._norm_out,
            lo,
            hi,
            out,
        ):
            raise ValueError("LWPR inputs must be finite")
        return out

    def _ready(self, models: Mapping[int, LWPR], keys: np.ndarray, X: np.ndarray) -> np.ndarray:
        """Refold the asked models that changed; X in the models' input units."""
        if self._stale:
            stale = self._stale.intersection(keys.tolist())
            if stale:
                self.refold(models, sorted(stale))
        return X / self._norm_in if self._norm_in is not None else X

    def refold(self, models: Mapping[int, LWPR], keys: list[int]) -> None:
        """Fold these models (each passed to `changed` before) now."""
        for k in keys:
            fields = models[k]._fields[0]
            # room for every field (trusted or not): the count is at hand, the trusted ones are not
            rows = 2 * fields.count
            if rows > self._room[k]:  # move to the end, with room to grow
                room = max(rows, 4)
                if self._end + room > len(self._matrix):
                    self._make_room(room)
                self._start[k], self._room[k] = self._end, room
                self._end += room
            self._fields[k] = fold_fields_into(
                fields.state,
                fields.trusted,
                fields.n_reg,
                fields.count,
                self._columns,
                self._n,
                self._diag_only,
                self._matrix,
                int(self._start[k]),
            )
            self._stale.discard(k)

    def _make_room(self, rows: int) -> None:
        """Compact the slots to the front when that leaves the matrix at most half full, else grow it."""
        keep = np.flatnonzero(self._room)  # every slot (a model never folded has none)
        rooms = np.maximum(2 * self._fields[keep], 4)
        if int(rooms.sum()) + rows <= len(self._matrix) // 2:
            order = np.argsort(self._start[keep], kind="stable")
            at = 0
            for k, room in zip(keep[order].tolist(), rooms[order].tolist()):
                used, s = 2 * int(self._fields[k]), int(self._start[k])
                self._matrix[at : at + used] = self._matrix[s : s + used]  # at <= s: rooms only shrink here
                self._start[k], self._room[k] = at, room
                at += room
            self._end = at
            self.compactions += 1
        if self._end + rows > len(self._matrix):
            bigger = np.zeros((max(2 * len(self._matrix), self._end + rows), self._matrix.shape[1]))
            bigger[: self._end] = self._matrix[: self._end]
            self._matrix = bigger
