"""The two compiled loops of an LWPR prediction: folding each field's PLS chain into one slope, and
evaluating the folded fields of many models at their inputs.

Learning from practice asks a few dozen small models for Q at every decision; in numpy each model
(or each group of models with the same number of fields) was a dozen array calls, and their
overhead was most of the cost of a decision. Here every prediction, of one model or of many, goes
through the same loop over the fields' `Predictor` rows, so `LWPR.predict` and
`batch.predict_models` give the same numbers by construction (no fastmath: IEEE double, in a
fixed order). They differ from the numpy products of `LWPR.predict_many` in the last bits (the
order of the sums, and the C library's exp against numpy's SIMD one).
"""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def fold_slopes(U: np.ndarray, P: np.ndarray, beta: np.ndarray, used: np.ndarray, out: np.ndarray) -> None:
    """out[f] = the linear map (x - mean_x) -> prediction of field f's first used[f] projections:
    with A = I, for each projection j: g = A^T U_j, slope += beta_j g, A -= P_j g^T.
    U, P: (fields, projections, n); beta: (fields, projections); out: (fields, n)."""
    fields, _, n = U.shape
    A = np.empty((n, n))
    g = np.empty(n)
    for f in range(fields):
        _fold_slope(U[f], P[f], beta[f], used[f], A, g, out[f])


@numba.njit(cache=True, nogil=True)
def _fold_slope(
    U: np.ndarray, P: np.ndarray, beta: np.ndarray, used: int, A: np.ndarray, g: np.ndarray, out: np.ndarray
) -> None:
    """One field's slope into out (n,): U, P (projections, n), beta (projections,); A (n, n) and g (n,)
    are scratch."""
    n = len(out)
    for a in range(n):
        for b in range(n):
            A[a, b] = 1.0 if a == b else 0.0
        out[a] = 0.0
    for j in range(used):
        for i in range(n):
            s = 0.0
            for k in range(n):
                s += A[k, i] * U[j, k]
            g[i] = s
        bj = beta[j]
        for i in range(n):
            out[i] += bj * g[i]
        for a in range(n):
            pa = P[j, a]
            for b in range(n):
                A[a, b] -= pa * g[b]


@numba.njit(cache=True, nogil=True)
def predictor_block(
    c: np.ndarray,
    D: np.ndarray,
    slope: np.ndarray,
    mean_x: np.ndarray,
    beta0: np.ndarray,
    counts: np.ndarray,
    diag_only: bool,
    out: np.ndarray,
) -> None:
    """The `Predictor` matrices of several models' trusted fields, end to end in `out`: the fields are
    rows of c, D, slope, mean_x, beta0, counts[m] of them for model m, whose matrix is its fields'
    rows of -q/2's coefficients in z = [x^2 (or vec(x x^T)), x, 1] (-D/2 on the quadratic part, D c,
    -c.D c / 2) followed by their local predictions' (slope, beta0 - slope.mean_x)."""
    row = 0
    at = 0
    for m in range(len(counts)):
        F = counts[m]
        for k in range(F):
            r = row + k
            _field_rows(out, at + k, at + F + k, D[r], c[r], slope[r], mean_x[r], beta0[r], diag_only)
        row += F
        at += 2 * F


@numba.njit(cache=True, nogil=True)
def _field_rows(
    out: np.ndarray,
    h: int,
    v: int,
    D: np.ndarray,
    c: np.ndarray,
    slope: np.ndarray,
    mean_x: np.ndarray,
    beta0: float,
    diag_only: bool,
) -> None:
    """One field's two `Predictor` rows: out[h] the coefficients of -q/2, out[v] its local prediction's."""
    n = len(c)
    quad = n if diag_only else n * n
    for i in range(quad + n + 1):
        out[h, i] = 0.0
        out[v, i] = 0.0
    if diag_only:
        for i in range(n):
            out[h, i] = -0.5 * D[i, i]
    else:
        for a in range(n):
            for b in range(n):
                out[h, a * n + b] = -0.5 * D[a, b]
    cdc = 0.0
    for a in range(n):
        dc = 0.0
        for b in range(n):
            dc += D[a, b] * c[b]
        out[h, quad + a] = dc
        cdc += dc * c[a]
    out[h, quad + n] = -0.5 * cdc
    sm = 0.0
    for i in range(n):
        out[v, quad + i] = slope[i]
        sm += slope[i] * mean_x[i]
    out[v, quad + n] = beta0 - sm


@numba.njit(cache=True, nogil=True)
def _predict_slot(
    matrix: np.ndarray, s0: int, F: int, X: np.ndarray, j: int, diag_only: bool, gaussian: bool, cutoff: float
) -> tuple[float, float, float]:
    """One model's fields (rows s0 .. s0 + 2 F of `matrix`) at X[j]: (sum of w v, sum of w, largest w) over
    the fields activated above `cutoff`."""
    n = X.shape[1]
    quad = n if diag_only else n * n
    total = 0.0
    acc = 0.0
    best = 0.0
    for k in range(F):
        h = 0.0
        if diag_only:
            for i in range(n):
                h += matrix[s0 + k, i] * (X[j, i] * X[j, i])
        else:
            for a in range(n):
                for b in range(n):
                    h += matrix[s0 + k, a * n + b] * (X[j, a] * X[j, b])
        v = 0.0
        for i in range(n):
            h += matrix[s0 + k, quad + i] * X[j, i]
            v += matrix[s0 + F + k, quad + i] * X[j, i]
        h += matrix[s0 + k, quad + n]
        v += matrix[s0 + F + k, quad + n]
        if gaussian:
            w = math.exp(h)
        else:
            w = 1.0 + 0.5 * h
            w = w * w if w > 0.0 else 0.0
        if w > cutoff:
            total += w
            acc += w * v
            best = max(best, w)
    return acc, total, best


@numba.njit(cache=True, nogil=True)
def predict_rows(
    matrix: np.ndarray,
    starts: np.ndarray,
    fields: np.ndarray,
    X: np.ndarray,
    diag_only: bool,
    gaussian: bool,
    cutoff: float,
    default: float,
    norm_out: float,
    out: np.ndarray,
    top: np.ndarray,
) -> None:
    """Model j's prediction at X[j] into out[j], and its largest activation into top[j] (0 where it
    predicts `default`). Model j's `Predictor` matrix is rows starts[j] .. starts[j] + 2 fields[j] of
    `matrix`: first each field's coefficients of -q/2 in z = [x^2 (or vec(x x^T)), x, 1], then its
    local prediction's (zero on the quadratic part)."""
    for j in range(len(starts)):
        acc, total, best = _predict_slot(matrix, starts[j], fields[j], X, j, diag_only, gaussian, cutoff)
        if total > 0.0:
            out[j] = acc / total * norm_out
            top[j] = best
        else:
            out[j] = default
            top[j] = 0.0


@numba.njit(cache=True, nogil=True)
def predict_keys_bounded(
    matrix: np.ndarray,
    starts: np.ndarray,
    fields: np.ndarray,
    keys: np.ndarray,
    X: np.ndarray,
    diag_only: bool,
    gaussian: bool,
    cutoff: float,
    default: float,
    norm_out: float,
    lo: np.ndarray,
    hi: np.ndarray,
    out: np.ndarray,
) -> bool:
    """`predict_rows` for the models named by `keys` (model k's slot: starts[k], fields[k]; a key past the
    arrays has no fields), each prediction held within [lo[k], hi[k]] as np.minimum(np.maximum(q, lo), hi)
    holds it (a NaN stays NaN; a key past `lo` is held at `default`). Returns False, computing nothing, if X
    holds a number that is not finite."""
    for j in range(X.shape[0]):
        for i in range(X.shape[1]):
            if not math.isfinite(X[j, i]):
                return False
    for j in range(len(keys)):
        k = keys[j]
        F = fields[k] if k < len(fields) else 0
        acc, total, _best = _predict_slot(matrix, starts[k] if F else 0, F, X, j, diag_only, gaussian, cutoff)
        q = acc / total * norm_out if total > 0.0 else default
        if k < len(lo):
            a, b = lo[k], hi[k]
            if q == q:
                q = q if q > a else a
                q = q if q < b else b
        else:
            q = default
        out[j] = q
    return True


# `fold_fields_into`'s columns: where each array it reads starts in a receptive field's state row
FOLD_NAMES = ("U", "P", "beta", "n_data", "c", "D", "mean_x", "beta0")


@numba.njit(cache=True, nogil=True)
def fold_fields_into(
    state: np.ndarray,
    trusted: np.ndarray,
    n_reg: np.ndarray,
    count: int,
    cols: np.ndarray,
    n: int,
    diag_only: bool,
    out: np.ndarray,
    start: int,
) -> int:
    """The `Predictor` matrix of one output's trusted fields (rows of `state`, fields' layout; `cols`
    as FOLD_NAMES) into out[start:], straight from their PLS chains through the per-field helpers of
    `fold_slopes` and `predictor_block` (so the same numbers), without the cached slopes. Returns the number of
    trusted fields F (2 F rows written)."""
    u_, p_, beta_, nd_, c_, d_, mx_, b0_ = cols[0], cols[1], cols[2], cols[3], cols[4], cols[5], cols[6], cols[7]
    F = 0
    for r in range(count):
        if trusted[r]:
            F += 1
    A = np.empty((n, n))
    g = np.empty(n)
    slope = np.empty(n)
    k = 0
    for r in range(count):
        if not trusted[r]:
            continue
        row = state[r]
        nr = n_reg[r]
        used = nr if row[nd_ + nr - 1] > 2 * n else nr - 1
        _fold_slope(
            row[u_ : u_ + n * n].reshape((n, n)),
            row[p_ : p_ + n * n].reshape((n, n)),
            row[beta_ : beta_ + n],
            used,
            A,
            g,
            slope,
        )  # fold_slopes
        _field_rows(
            out,
            start + k,
            start + F + k,
            row[d_ : d_ + n * n].reshape((n, n)),
            row[c_ : c_ + n],
            slope,
            row[mx_ : mx_ + n],
            row[b0_],
            diag_only,
        )  # predictor_block
        k += 1
    return F
