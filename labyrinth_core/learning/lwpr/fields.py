"""The receptive fields of one LWPR output, stored as stacked arrays (one row per field).

Rows make the hot paths vectorised: the prediction is a few numpy operations over all rows,
whatever the number of fields; an update (update) gathers the rows into one block, the
compiled kernels update the rows the sample reaches and write the block back. Notation follows
Vijayakumar, D'Souza & Schaal (2005), in normalised units:

- `c` centre, `D = M^T M` distance metric (M upper triangular, or diagonal), `alpha` its learning
  rates, `b = log(alpha)` and `h_meta` the second-order (meta) learning traces;
- `mean_x`, `var_x`, `beta0`: the field's weighted input mean and variance and output mean;
- per projection r: `U` direction, `P` regression of the residual input on it, `beta` slope,
  the forgetting sums `SXresYres`, `SSXres`, `SSs2`, `SSYres`, `sum_w`, `n_data`, `lam`, the
  leave-one-out error sum `sum_e_cv2` and the metric's PRESS traces `H`, `r`;
- `slope`: the field's linear map (x - mean_x) -> prediction, derived from U, P, beta on demand.

Predictions use a `Predictor`: the trusted fields only, folded into one matrix, rebuilt after any
change, and evaluated by a compiled loop (predict).
"""

from __future__ import annotations

import functools

import numpy as np

from .predict import fold_slopes, predictor_block

# The named arrays, by the shape of one field's entry (a field has at most n_in projections):
# (n_in,), (n_in, n_in), (projections, n_in), (projections,), and scalars; then the integer/boolean ones.
VECTORS = ("c", "mean_x", "var_x")
MATRICES = ("M", "D", "alpha", "b", "h_meta")
PROJECTION_VECTORS = ("U", "P", "SXresYres", "SSXres")
PROJECTION_SCALARS = ("beta", "SSs2", "SSYres", "sum_w", "sum_e_cv2", "n_data", "lam", "H", "r")
SCALARS = ("beta0", "sum_e2", "SSp")
FLAGS = ("n_reg", "trusted")
STATE = VECTORS + MATRICES + PROJECTION_VECTORS + PROJECTION_SCALARS + SCALARS + FLAGS
FLOATS = VECTORS + MATRICES + PROJECTION_VECTORS + PROJECTION_SCALARS + SCALARS + ("slope",)  # `slope` is derived


class Predictor:
    """The trusted fields folded into one matrix (made by `predict.predictor_block`): with
    features z = [x^2 (or vec(x x^T) for full metrics), x, 1], each field's -q/2 = -(x - c)^T D (x - c)/2
    and its local prediction beta0 + slope.(x - mean_x) are both linear in z, so the matrix holds
    each field's coefficients of the one (its first `fields` rows) and of the other (the rest).
    `predict.predict_rows` evaluates it at one input per model; `evaluate_many` at many inputs.
    """

    def __init__(self, matrix: np.ndarray, n_in: int, diag_only: bool) -> None:
        self.matrix = matrix
        self.fields = len(matrix) // 2
        self.n_in = n_in
        self.diag_only = diag_only

    def features(self, X: np.ndarray) -> np.ndarray:
        """z for each row of X, shape (m, features)."""
        quad = X * X if self.diag_only else (X[:, :, None] * X[:, None, :]).reshape(len(X), -1)
        return np.hstack([quad, X, np.ones((len(X), 1))])

    def evaluate_many(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """... at each row of X: two arrays of shape (m, fields)."""
        r = self.features(X) @ self.matrix.T
        return r[:, : self.fields], r[:, self.fields :]


def _shape(name: str, n: int) -> tuple[int, ...]:
    if name in VECTORS or name in PROJECTION_SCALARS or name == "slope":
        return (n,)
    if name in MATRICES or name in PROJECTION_VECTORS:
        return (n, n)
    return ()


@functools.cache
def _layout(n_in: int) -> tuple[dict[str, tuple[int, int, tuple[int, ...]]], int]:
    """Where each named array lives in a state row: name -> (first column, end column, shape), and the row's width
    (the same for every model of n_in inputs: worked out once)."""
    columns = {}
    start = 0
    for name in FLOATS:
        shape = _shape(name, n_in)
        size = int(np.prod(shape, dtype=int))
        columns[name] = (start, start + size, shape)
        start += size
    return columns, start


# new-field rows of shared initial metrics: key -> (row, M, alpha)
_NEW_ROWS: dict[tuple, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}


class BlockViews:
    """`block`'s columns as the named arrays (`b.M` is (rows, n, n), ...), each made on first use: an update
    reads most of them, a distance or a fold only a few."""

    def __init__(self, block: np.ndarray, columns: dict[str, tuple[int, int, tuple[int, ...]]]) -> None:
        self._block = block
        self._columns = columns

    def __getattr__(self, name: str) -> np.ndarray:
        try:
            a, b, shape = self._columns[name]
        except KeyError:
            raise AttributeError(name) from None
        view = self._block[:, a:b].reshape((len(self._block), *shape))
        setattr(self, name, view)
        return view


class ReceptiveFields:
    """All receptive fields of one output; `count` rows are in use.

    Every float of a field lives in one row of `state`, and each named array (`c`, `M`, `U`, ...)
    is a view of its columns: gathering fields, writing them back or checking them for non-finite
    numbers is one operation, not one per array.
    """

    def __init__(self, n_in: int, capacity: int = 8) -> None:
        self.n_in = n_in
        self.count = 0
        self.stale: set[int] = set()
        self._predictor: Predictor | None = None
        self._columns, self.width = _layout(n_in)
        self._views: list[str] = []  # the named views made so far (of the current `state`)
        self.state = np.zeros((capacity, self.width))
        self.n_reg = np.zeros(capacity, dtype=np.int64)
        self.trusted = np.zeros(capacity, dtype=bool)
        self.capacity = capacity

    def __getattr__(self, name: str) -> np.ndarray:
        """A named array (`c`, `M`, ...): a view of `state`'s columns, made on first use (learning from
        practice makes hundreds of models, most of whose arrays only the compiled update reads)."""
        columns = self.__dict__.get("_columns")
        if columns is None or name not in columns:
            raise AttributeError(name)
        a, b, shape = columns[name]
        view = self.state[:, a:b].reshape((self.capacity, *shape))
        self.__dict__[name] = view
        self._views.append(name)
        return view

    def _shape(self, name: str) -> tuple[int, ...]:
        """The shape of one field's entry in array `name`."""
        return _shape(name, self.n_in)

    def _allocate(self, capacity: int) -> None:
        state = np.zeros((capacity, self.width))
        state[: self.count] = self.state[: self.count]
        n_reg = np.zeros(capacity, dtype=np.int64)
        n_reg[: self.count] = self.n_reg[: self.count]
        trusted = np.zeros(capacity, dtype=bool)
        trusted[: self.count] = self.trusted[: self.count]
        self.state, self.n_reg, self.trusted = state, n_reg, trusted
        for name in self._views:  # views of the old state
            del self.__dict__[name]
        self._views.clear()
        self.capacity = capacity

    # --- rows -------------------------------------------------------------------------------
    def add(
        self,
        centre: np.ndarray,
        y: float,
        M: np.ndarray,
        alpha: np.ndarray,
        n_reg: int,
        init_lambda: float,
        init_S2: float,
    ) -> int:
        """A new, untrusted field at `centre` predicting `y`, with metric M^T M and rates `alpha`."""
        if self.count == self.capacity:
            self._allocate(2 * self.capacity)
        k = self.count
        self.count += 1
        self.state[k] = self._new_row(M, alpha, n_reg, init_lambda, init_S2)
        self.c[k] = centre
        self.beta0[k] = y
        self.trusted[k] = False
        self.n_reg[k] = n_reg
        self.stale.discard(k)
        self._predictor = None
        return k

    def _new_row(self, M: np.ndarray, alpha: np.ndarray, n_reg: int, init_lambda: float, init_S2: float) -> np.ndarray:
        """A new field's state row, centre and mean output left 0. Rows of a model's own initial metric and rates
        (read-only arrays, shared by its fields) are made once (practice adds a field or two per decision)."""
        shared = not (M.flags.writeable or alpha.flags.writeable)
        key = (id(M), id(alpha), self.n_in, n_reg, init_lambda, init_S2)
        if shared and key in _NEW_ROWS:
            return _NEW_ROWS[key][0]
        row = np.zeros(self.width)
        b = self.views(row[None, :])
        eye = np.eye(self.n_in)
        b.M[0] = M
        b.D[0] = M.T @ M
        b.alpha[0] = alpha
        b.b[0] = np.log(alpha + 1e-10)
        b.U[0] = eye
        b.P[0] = eye
        b.SSs2[0, :n_reg] = init_S2
        b.sum_w[0, :n_reg] = 1e-10
        b.n_data[0, :n_reg] = 1e-10
        b.lam[0, :n_reg] = init_lambda
        if shared:
            row.setflags(write=False)
            _NEW_ROWS[key] = (row, M, alpha)  # M and alpha kept alive: their ids stay theirs
        return row

    def remove(self, k: int) -> None:
        """Drop field k; the last field takes its row (as the reference does)."""
        last = self.count - 1
        if k != last:
            self.state[k] = self.state[last]
            self.n_reg[k] = self.n_reg[last]
            self.trusted[k] = self.trusted[last]
            if last in self.stale:
                self.stale.add(k)
        self.stale.discard(last)
        self.count = last
        self._predictor = None

    def views(self, block: np.ndarray) -> BlockViews:
        """Named views (`c`, `M`, `U`, ...) of a block of rows gathered from `state`."""
        return BlockViews(block, self._columns)

    def changed(self, rows: list[int]) -> None:
        """These rows were updated (update.commit wrote them): their slopes and the predictor are stale."""
        self.stale.update(rows)
        self._predictor = None

    # --- prediction -------------------------------------------------------------------------
    def projections_used(self, k: int) -> int:
        """The last projection predicts only once it has seen 2 * n_in (weighted) samples."""
        n_reg = int(self.n_reg[k])
        return n_reg if self.n_data[k, n_reg - 1] > 2 * self.n_in else n_reg - 1

    def refresh_slopes(self) -> None:
        """Fold each updated field's PLS chain (U, P, beta) into one linear map of x - mean_x."""
        if self.stale:
            _refresh_slopes_of([(self, np.array(sorted(self.stale), dtype=np.int64))])
        self.stale.clear()

    def predictor(self, diag_only: bool) -> Predictor:
        """The trusted fields folded for prediction (cached until a field changes): `fold_predictors`'
        one path, so a model folded alone and among others has the same matrix."""
        if self._predictor is None:
            fold_predictors([self], diag_only)
        return self._predictor

    def error(self, k: int) -> float:
        """The field's weighted leave-one-out MSE, or inf before it has gathered error statistics."""
        if self.n_data[k, 0] * (1.0 - self.lam[k, 0]) <= 0.1:
            return float("inf")
        used = max(self.projections_used(k), 1)
        return float(self.sum_e_cv2[k, used - 1] / self.sum_w[k, used - 1])

    # --- serialisation ------------------------------------------------------------------------
    def to_dict(self) -> dict[str, list]:
        return {name: getattr(self, name)[: self.count].tolist() for name in STATE}

    @classmethod
    def from_dict(cls, n_in: int, data: dict[str, list]) -> ReceptiveFields:
        missing = set(STATE) - set(data)
        if missing:
            raise ValueError(f"LWPR state lacks {sorted(missing)}")
        count = len(data["c"])
        fields = cls(n_in, capacity=max(count, 8))
        fields.count = count
        for name in STATE:
            arr = np.asarray(data[name], dtype=getattr(fields, name).dtype)
            expected = (count, *fields._shape(name))
            if arr.shape != expected:
                raise ValueError(f"LWPR state {name!r} has shape {arr.shape}, expected {expected}")
            getattr(fields, name)[:count] = arr
        if not np.isfinite(fields.state[:count]).all():
            raise ValueError("LWPR state holds non-finite numbers")
        if count and (fields.n_reg[:count].min() < 1 or fields.n_reg[:count].max() > n_in):
            raise ValueError(f"LWPR state has a field with a projection count outside 1..{n_in}")
        fields.stale = set(range(count))
        return fields


def fold_predictors(fieldsets: list[ReceptiveFields], diag_only: bool) -> list[Predictor]:
    """`f.predictor(diag_only)` for each f, with the stale slopes and the new predictors of all of them
    computed in one pass: the same numbers, field by field, as each f rebuilding its own. Only trusted
    fields predict, so only their slopes are brought up to date (the others stay stale until trusted)."""
    todo = [(f, np.flatnonzero(f.trusted[: f.count])) for f in fieldsets if f._predictor is None]
    for f, r in todo:
        if not len(r):  # nothing trusted yet (a young model): it predicts its default
            f._predictor = _EMPTY[diag_only, f.n_in]
    todo = [(f, r) for f, r in todo if len(r)]
    if todo:
        _refresh_slopes_of([(f, r) for f, r in todo if f.stale])
        f0 = todo[0][0]
        b = f0.views(np.concatenate([f.state[r] for f, r in todo]) if len(todo) > 1 else f0.state[todo[0][1]])
        n = f0.n_in
        counts = np.array([len(r) for _, r in todo], dtype=np.int64)
        matrix = np.empty((2 * len(b.c), (n if diag_only else n * n) + n + 1))
        predictor_block(b.c, b.D, b.slope, b.mean_x, b.beta0, counts, diag_only, matrix)
        at = 0
        for f, r in todo:
            f._predictor = Predictor(matrix[at : at + 2 * len(r)], n, diag_only)
            at += 2 * len(r)
    return [f._predictor for f in fieldsets]


class _Empty(dict):
    """(diag_only, n_in) -> the Predictor of no field, shared by every model with no trusted field (learning
    from practice's young models: most of them)."""

    def __missing__(self, key: tuple[bool, int]) -> Predictor:
        diag_only, n = key
        rows = np.zeros((0, (n if diag_only else n * n) + n + 1))
        rows.setflags(write=False)
        predictor = self[key] = Predictor(rows, n, diag_only)
        return predictor


_EMPTY = _Empty()


def _refresh_slopes_of(todo: list[tuple[ReceptiveFields, np.ndarray]]) -> None:
    """ReceptiveFields.refresh_slopes for the stale fields among `rows` of each f, all at once."""
    stale = []
    for f, rows in todo:
        k = np.array(sorted(f.stale.intersection(rows.tolist())), dtype=np.int64)
        if len(k):
            stale.append((f, k))
    if not stale:
        return
    n = stale[0][0].n_in
    b = stale[0][0].views(np.concatenate([f.state[k] for f, k in stale]))
    n_reg = np.concatenate([f.n_reg[k] for f, k in stale])
    used = np.where(b.n_data[np.arange(len(n_reg)), n_reg - 1] > 2 * n, n_reg, n_reg - 1)  # projections_used
    slope = np.empty((len(used), n))
    fold_slopes(b.U, b.P, b.beta, used, slope)
    at = 0
    for f, k in stale:
        f.slope[k] = slope[at : at + len(k)]
        at += len(k)
        f.stale.difference_update(k.tolist())
