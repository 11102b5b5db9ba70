"""The receptive fields' incremental update, compiled (Vijayakumar, D'Souza & Schaal 2005, section 3 and
appendix): one loop over the fields a sample reaches, each field's row of state updated in place.

Learning from practice updates four small models per decision; written as numpy operations on a few
rows, nearly all of an update's cost was the ~80 calls' overhead. Here a field's update is plain
scalar arithmetic in the order the numpy version computed it (elementwise operations and sums over
the projection axis taken in sequence, as numpy sums fewer than 8 numbers), so the numbers are the
same. Two steps stay in numpy, between the kernels (update.learn_fields): the activation
w = exp(-q/2) and the 4th power of the error ratio (numpy's SIMD exp and pow and the C library's
differ in the last bit for about one number in twenty). With meta learning, the learning rates'
exp(b) is the C library's here (that option's numbers may differ from the numpy version's in the
last bits; it is off by default and learning from practice does not use it).

For one field, in order: its weighted means; the incremental PLS regression (projection directions
U, residual regressions P, slopes beta, with forgetting); the distance metric D = M^T M by one
gradient step on the leave-one-out (PRESS) cost plus its penalty, optionally with learned learning
rates; a new projection if the last one still cut the error enough; then the forgetting factors
anneal. Every number is in normalised units; `columns` says where each named array starts in a row
(fields._layout). error_model="numpy": a division by zero gives inf or NaN, as in numpy (the caller
refuses an update that leaves a non-finite number), instead of raising.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np

# The state row's named arrays this kernel reads, in the order of `columns` (their first column each).
NAMES = (
    "c",
    "mean_x",
    "var_x",
    "M",
    "D",
    "alpha",
    "b",
    "h_meta",
    "U",
    "P",
    "SXresYres",
    "SSXres",
    "beta",
    "SSs2",
    "SSYres",
    "sum_w",
    "sum_e_cv2",
    "n_data",
    "lam",
    "H",
    "r",
    "beta0",
    "sum_e2",
    "SSp",
)
(
    C,
    MEAN_X,
    VAR_X,
    M_,
    D_,
    ALPHA,
    B,
    H_META,
    U_,
    P_,
    SXY,
    SSX,
    BETA,
    SSS2,
    SSY,
    SUM_W,
    SUM_E_CV2,
    N_DATA,
    LAM,
    H_,
    R_,
    BETA0,
    SUM_E2,
    SSP,
) = range(len(NAMES))


@numba.njit(cache=True, error_model="numpy")
def distances(states: tuple, counts: np.ndarray, X: np.ndarray, cols: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """q = (x - c)^T M^T M (x - c) of the first counts[j] rows of states[j] at x = X[j], for every j, end to end,
    and starts: where each j's rows begin, then the end. Reads only each row's centre and metric."""
    groups = len(counts)
    starts = np.zeros(groups + 1, dtype=np.int64)
    for j in range(groups):
        starts[j + 1] = starts[j] + counts[j]
    n = X.shape[1]
    q = np.empty(starts[groups])
    c, m = cols[C], cols[M_]
    for j in range(groups):
        x = X[j]
        for k in range(counts[j]):
            row = states[j][k]
            total = 0.0
            for a in range(n):
                mdx = 0.0
                for b in range(n):
                    mdx += row[m + a * n + b] * (x[b] - row[c + b])
                total += mdx * mdx
            q[starts[j] + k] = total
    return q, starts


@numba.njit(cache=True, error_model="numpy")
def gather_reached(
    states: tuple, n_regs: tuple, trusteds: tuple, starts: np.ndarray, w: np.ndarray, min_w: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A copy of the rows activated above min_w (w: every row's activation, j's rows from starts[j]), in order, as
    one block (`write_back` returns it): (state, n_reg, trusted, owner: each row's j, local: its row in states[j],
    top: each j's largest activation (0 with no row), best: its first row activated that much (-1 with no row))."""
    groups = len(starts) - 1
    top = np.zeros(groups)
    best = np.full(groups, -1)
    rows = 0
    for g in range(groups):
        for i in range(starts[g], starts[g + 1]):
            if best[g] < 0 or w[i] > top[g]:
                top[g] = w[i]
                best[g] = i - starts[g]
            if w[i] > min_w:
                rows += 1
    state = np.empty((rows, states[0].shape[1]))
    n_reg = np.empty(rows, dtype=np.int64)
    trusted = np.empty(rows, dtype=np.bool_)
    owner = np.empty(rows, dtype=np.int64)
    local = np.empty(rows, dtype=np.int64)
    at = 0
    for g in range(groups):
        for i in range(starts[g], starts[g + 1]):
            if w[i] > min_w:
                k = i - starts[g]
                state[at] = states[g][k]
                n_reg[at] = n_regs[g][k]
                trusted[at] = trusteds[g][k]
                owner[at] = g
                local[at] = k
                at += 1
    return state, n_reg, trusted, owner, local, top, best


@numba.njit(cache=True, error_model="numpy")
def write_back(
    state: np.ndarray,
    n_reg: np.ndarray,
    trusted: np.ndarray,
    owner: np.ndarray,
    local: np.ndarray,
    states: tuple,
    n_regs: tuple,
    trusteds: tuple,
) -> None:
    """`gather_reached`'s inverse: every row of the block back where it came from."""
    for i in range(len(owner)):
        g, k = owner[i], local[i]
        states[g][k] = state[i]
        n_regs[g][k] = n_reg[i]
        trusteds[g][k] = trusted[i]


@numba.njit(cache=True, error_model="numpy")
def _sum_project(
    row: np.ndarray, x: np.ndarray, n: int, used: int, u: int, p: int, s: np.ndarray, xres: np.ndarray
) -> None:
    """PLS projections of x: s_j = U_j . x_j, x_{j+1} = x_j - P_j s_j, for the first `used` projections;
    s_j = 0 beyond them."""
    for k in range(n):
        xres[0, k] = x[k]
    for j in range(n):
        s[j] = 0.0
    for j in range(used):
        acc = 0.0
        for k in range(n):
            acc += row[u + j * n + k] * xres[j, k]
        s[j] = acc
        if j + 1 < used:
            for k in range(n):
                xres[j + 1, k] = xres[j, k] - row[p + j * n + k] * acc


class KernelParams(NamedTuple):
    """The settings the kernels read, by name; they take them as one flat array (`array()`: a compiled
    call's cost grows with its argument count), read at the indices named below, in this order."""

    min_w: float  # rows activated at most this much are not updated
    gaussian: bool  # the kernel: Gaussian, else bisquare
    diag_only: bool  # a diagonal distance metric
    penalty: float  # the metric's penalty, already divided by n_in
    meta: bool  # learned learning rates
    meta_rate: float
    update_D: bool  # the metric learns at all
    add_threshold: float  # a new projection when the last one cut the error below this ratio
    init_lambda: float  # forgetting factors: initial, final, annealing rate
    final_lambda: float
    tau_lambda: float
    init_S2: float  # a new projection's SSs2
    trust_after: float  # (weighted) samples before a field predicts

    def array(self) -> np.ndarray:
        out = np.array(self, dtype=np.float64)
        out.setflags(write=False)
        return out


# Where each of KernelParams' settings is in the kernels' `params` array (tests check the order).
(
    MIN_W,
    GAUSSIAN,
    DIAG_ONLY,
    PENALTY,
    META,
    META_RATE,
    UPDATE_D,
    ADD_THRESHOLD,
    INIT_LAMBDA,
    FINAL_LAMBDA,
    TAU_LAMBDA,
    INIT_S2,
    TRUST_AFTER,
) = range(len(KernelParams._fields))


@numba.njit(cache=True, error_model="numpy")
def _derivatives(w: float, q: float, gaussian: bool) -> tuple[float, float]:
    """dw/dq and d2w/dq2 at q (w = w(q))."""
    if gaussian:
        return -0.5 * w, 0.25 * w
    root = 1.0 - 0.25 * q
    return (-0.5 * root, 0.125) if root > 0 else (0.0, 0.0)


@numba.njit(cache=True, error_model="numpy")
def _finish(
    row: np.ndarray, n_reg: np.ndarray, i: int, n: int, params: np.ndarray, cols: np.ndarray, yp: float
) -> float:
    """The end of a row's update: maybe a new projection, then the forgetting factors anneal. Returns the
    row's prediction at its sample (yp, the regression's, plus the mean output)."""
    u_, p_, sss2, sum_w, sum_e_cv2 = cols[U_], cols[P_], cols[SSS2], cols[SUM_W], cols[SUM_E_CV2]
    n_data, lam, beta0, ssp = cols[N_DATA], cols[LAM], cols[BETA0], cols[SSP]
    nr = n_reg[i]
    last = nr - 1
    # a new projection when the last one cut the leave-one-out error below add_threshold of the one
    # before, once it has seen nearly all the field's data
    if nr < n:
        before = nr - 2 if nr >= 2 else n + nr - 2
        mse_last = row[sum_e_cv2 + last] / row[sum_w + last] + 1e-10
        mse_before = row[sum_e_cv2 + before] / row[sum_w + before] + 1e-10
        n_last = row[n_data + last]
        if (
            mse_last < params[ADD_THRESHOLD] * mse_before
            and n_last > 0.99 * row[n_data]
            and n_last * (1.0 - row[lam + last]) > 0.5
        ):
            j = nr
            row[sss2 + j] = params[INIT_S2]
            for k in range(n):
                row[u_ + j * n + k] = 0.0
                row[p_ + j * n + k] = 0.0
            row[u_ + j * n + j] = 1.0
            row[p_ + j * n + j] = 1.0
            row[sum_w + j] = 1e-10
            row[lam + j] = params[INIT_LAMBDA]
            row[ssp] = 0.0
            nr = j + 1
            n_reg[i] = nr
    tau = params[TAU_LAMBDA]
    for j in range(nr):
        row[n_data + j] = row[n_data + j] * row[lam + j] + 1.0
        row[lam + j] = tau * row[lam + j] + params[FINAL_LAMBDA] * (1.0 - tau)
    return yp + row[beta0]


@numba.njit(cache=True, error_model="numpy")
def update_regression(
    state: np.ndarray,
    n_reg: np.ndarray,
    trusted: np.ndarray,
    owner: np.ndarray,
    X: np.ndarray,
    Y: np.ndarray,
    w: np.ndarray,
    params: np.ndarray,
    cols: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The first half of the update of every row activated above params[MIN_W], in place: means, PLS
    regression, error statistics, trust; the rows that take no metric step are finished too (`_finish`).
    Returns each row's prediction at its sample after the update (NaN for the rows not reached, and for
    those still `pending`: the metric's step, `update_metric`, is to come), and what that step needs: per
    row its projections s after the update (rows, n), (yp, e, e_cv, ratio) (rows, 4): the prediction
    after the update (less beta0), its error, the leave-one-out error, and sum_e2 / E, whose 4th power
    the caller takes (numpy's power, as before: its SIMD pow and the C library's differ in the last bit
    now and then), and the number of pending rows."""
    rows, n = state.shape[0], X.shape[1]
    out = np.full(rows, np.nan)
    pending = np.zeros(rows, dtype=np.bool_)
    n_pending = 0
    s_out = np.zeros((rows, n))
    errors = np.zeros((rows, 4))
    s = np.zeros(n)
    xres = np.zeros((n, n))
    xmz = np.zeros(n)
    e_cv = np.zeros(n)
    target = np.zeros(n)
    mean_x, var_x, u_, p_, sxy, ssx = cols[MEAN_X], cols[VAR_X], cols[U_], cols[P_], cols[SXY], cols[SSX]
    beta, sss2, ssy, sum_w, sum_e_cv2 = cols[BETA], cols[SSS2], cols[SSY], cols[SUM_W], cols[SUM_E_CV2]
    n_data, lam, beta0, sum_e2, ssp = cols[N_DATA], cols[LAM], cols[BETA0], cols[SUM_E2], cols[SSP]
    for i in range(rows):
        wi = w[i]
        if not wi > params[MIN_W]:
            continue
        row = state[i]
        x = X[owner[i]]
        y = Y[owner[i]]
        nr = n_reg[i]
        last = nr - 1

        # weighted means
        remembered = row[sum_w] * row[lam]
        inv = 1.0 / (remembered + wi)
        for k in range(n):
            row[mean_x + k] = (remembered * row[mean_x + k] + wi * x[k]) * inv
            xmz[k] = x[k] - row[mean_x + k]
            row[var_x + k] = (remembered * row[var_x + k] + wi * xmz[k] * xmz[k]) * inv
        row[beta0] = (remembered * row[beta0] + wi * y) * inv
        ymz = y - row[beta0]

        # incremental PLS; e_cv[j]: the residual after j+1 projections, predicted without this sample
        _sum_project(row, xmz, n, nr, u_, p_, s, xres)
        acc = 0.0
        for j in range(n):
            acc += row[beta + j] * s[j]
            e_cv[j] = ymz - acc
        for j in range(nr):
            row[sum_w + j] = row[sum_w + j] * row[lam + j] + wi
        target[0] = ymz
        for j in range(1, n):
            target[j] = e_cv[j - 1]
        for j in range(nr):
            # projection directions forget more slowly than the regressions on them
            norm2 = 0.0
            for k in range(n):
                v = row[sxy + j * n + k] * (0.9 + 0.1 * row[lam + j]) + (wi * target[j]) * xres[j, k]
                row[sxy + j * n + k] = v
                norm2 += v * v
            if norm2 > 1e-24:  # else keep the old direction while its statistics are still all but zero
                root = math.sqrt(norm2)
                for k in range(n):
                    row[u_ + j * n + k] = row[sxy + j * n + k] / root
        ssp_add = 0.0
        for j in range(n):
            if j < nr:
                lj = row[lam + j]
                ws = wi * s[j]
                row[sss2 + j] = lj * row[sss2 + j] + ws * s[j]
                row[ssy + j] = lj * row[ssy + j] + target[j] * ws
                for k in range(n):
                    row[ssx + j * n + k] = lj * row[ssx + j * n + k] + ws * xres[j, k]
                row[beta + j] = row[ssy + j] / row[sss2 + j]
                for k in range(n):
                    row[p_ + j * n + k] = row[ssx + j * n + k] / row[sss2 + j]
                ssp_add += ws * ws / row[sss2 + j]
            else:
                ssp_add += 0.0
        row[ssp] = row[lam + last] * row[ssp] + ssp_add

        s2 = s_out[i]
        _sum_project(row, xmz, n, nr, u_, p_, s2, xres)
        # the last projection predicts only once it has seen 2 * n_in (weighted) samples
        used = nr if row[n_data + last] > 2 * n else last
        yp = 0.0
        for j in range(n):
            yp += row[beta + j] * s2[j] * (1.0 if j < used else 0.0)
        e = ymz - yp
        if row[n_data] * (1.0 - row[lam]) > 0.1:
            row[sum_e2] = row[sum_e2] * row[lam + last] + wi * e * e
            for j in range(nr):
                row[sum_e_cv2 + j] = row[sum_e_cv2 + j] * row[lam + j] + wi * e_cv[j] * e_cv[j]
        if row[n_data] > params[TRUST_AFTER]:
            trusted[i] = True
        errors[i, 0] = yp
        errors[i, 1] = e
        errors[i, 2] = e_cv[used - 1 if used > 1 else 0] if used > 0 else ymz
        E = row[sum_e_cv2 + max(last if row[n_data + last] > 2 * n else last - 1, 0)]
        errors[i, 3] = row[sum_e2] / (E + 1e-10)
        if params[UPDATE_D] != 0 and row[n_data] * (1.0 - row[lam]) > 0.1:
            pending[i] = True
            n_pending += 1
        else:
            out[i] = _finish(row, n_reg, i, n, params, cols, yp)
    return out, pending, s_out, errors, n_pending


@numba.njit(cache=True, error_model="numpy")
def update_metric(
    state: np.ndarray,
    n_reg: np.ndarray,
    owner: np.ndarray,
    X: np.ndarray,
    w: np.ndarray,
    q: np.ndarray,
    out: np.ndarray,
    pending: np.ndarray,
    s_all: np.ndarray,
    errors: np.ndarray,
    ratio4: np.ndarray,
    params: np.ndarray,
    cols: np.ndarray,
) -> None:
    """The second half, after `update_regression`, of its `pending` rows: the distance metric's
    (meta-)gradient step on J = E/W + penalty * sum(D^2), then `_finish`; their predictions go to `out`."""
    rows, n = state.shape[0], X.shape[1]
    ps = np.zeros(n)
    pse = np.zeros(n)
    dqdm = np.zeros((n, n))
    djdm = np.zeros((n, n))
    md = np.zeros((n, n))
    dx = np.zeros(n)
    gaussian, diag_only, meta = params[GAUSSIAN] != 0, params[DIAG_ONLY] != 0, params[META] != 0
    penalty, meta_rate = params[PENALTY], params[META_RATE]
    c, m_, d_, alpha_, b_, hm = cols[C], cols[M_], cols[D_], cols[ALPHA], cols[B], cols[H_META]
    sss2, sum_w, sum_e_cv2, n_data, lam, h_, r_ = (
        cols[SSS2],
        cols[SUM_W],
        cols[SUM_E_CV2],
        cols[N_DATA],
        cols[LAM],
        cols[H_],
        cols[R_],
    )
    for i in range(rows):
        if not pending[i]:
            continue
        wi = w[i]
        dwdq, ddwdqdq = _derivatives(wi, q[i], gaussian)
        row = state[i]
        x = X[owner[i]]
        s = s_all[i]
        yp, e, e_cv, nr = errors[i, 0], errors[i, 1], errors[i, 2], n_reg[i]
        last = nr - 1
        lam0 = row[lam]
        hh = 0.0
        for j in range(n):
            ok = j < nr and row[n_data + j] * (1.0 - lam0) > 0.1
            ps[j] = s[j] / row[sss2 + j] if ok else 0.0
            pse[j] = e * ps[j]
            hh += ps[j] * s[j]
        h = wi * hh
        W = row[sum_w]
        E = row[sum_e_cv2 + max(last if row[n_data + last] > 2 * n else last - 1, 0)]
        t4 = ratio4[i]
        transient = t4 if not t4 > 1.0 else 1.0  # np.minimum(1, t4): a NaN stays NaN
        e_cv2 = e_cv * e_cv
        acc = 0.0
        for j in range(n):
            acc += 2.0 * pse[j] * row[h_ + j] + 2.0 * ps[j] * ps[j] * row[r_ + j]
        dJ1dw = (-E / W + e_cv2 - acc) / W
        wW = wi / W
        for k in range(n):
            dx[k] = x[k] - row[c + k]
        for a in range(n):
            acc = 0.0
            for k in range(n):
                acc += row[m_ + a * n + k] * dx[k]
            for k in range(n):
                dqdm[a, k] = 2.0 * acc * dx[k]
        for a in range(n):
            for k in range(n):
                acc = 0.0
                for l in range(n):
                    acc += row[m_ + a * n + l] * row[d_ + l * n + k]
                md[a, k] = acc
        for a in range(n):
            for k in range(n):
                inside = k == a if diag_only else k >= a
                djdm[a, k] = (wW * 4.0 * penalty * md[a, k] + dJ1dw * (dqdm[a, k] * dwdq)) if inside else 0.0
        if meta:
            sPse = 0.0
            for j in range(n):
                sPse += s[j] * pse[j]
            acc = 0.0
            for j in range(n):
                acc += 4.0 * (pse[j] / W + ps[j] * sPse) * row[h_ + j]
            ddJ1dwdw = (2.0 * (e * e * h / wi - e_cv2 / W) + E / (W * W) + acc) / W
            for a in range(n):
                m2sum = 0.0
                for k in range(n):
                    m2sum += row[m_ + a * n + k] * row[m_ + a * n + k]
                for k in range(n):
                    if not (k == a if diag_only else k >= a):
                        continue
                    mak = row[m_ + a * n + k]
                    ddJ2 = 4.0 * penalty * (row[d_ + k * n + k] + m2sum + mak * mak)
                    dwdm = dqdm[a, k] * dwdq
                    ddw = ddwdqdq * dqdm[a, k] * dqdm[a, k] + 2.0 * dwdq * (dx[k] * dx[k])
                    ddJ = wW * ddJ2 + dJ1dw * ddw + ddJ1dwdw * dwdm * dwdm
                    # incremental delta-bar-delta (Sutton 1992) with the reference's clipping
                    rate_step = min(max(meta_rate * transient * djdm[a, k] * row[hm + a * n + k], -0.1), 0.1)
                    row[b_ + a * n + k] = min(max(row[b_ + a * n + k] - rate_step, -10.0), 10.0)
                    al = math.exp(row[b_ + a * n + k])
                    row[alpha_ + a * n + k] = al
                    decay = max(0.0, 1.0 - al * ddJ * transient)
                    row[hm + a * n + k] = row[hm + a * n + k] * decay - al * transient * djdm[a, k]
        largest = 0.0
        for a in range(n):
            for k in range(n):
                if k == a if diag_only else k >= a:
                    largest = max(largest, abs(row[m_ + a * n + k]))
        for a in range(n):
            for k in range(n):
                if k == a if diag_only else k >= a:
                    al = row[alpha_ + a * n + k]
                    delta = al * transient * djdm[a, k]
                    if delta > 0.1 * largest:  # a step that would widen the field too fast
                        row[alpha_ + a * n + k] = 0.5 * al
                    else:
                        row[m_ + a * n + k] -= delta
        for a in range(n):
            for k in range(n):
                acc = 0.0
                for l in range(n):
                    acc += row[m_ + l * n + a] * row[m_ + l * n + k]
                row[d_ + a * n + k] = acc
        scale = wi / (1.0 - h) * transient
        for j in range(n):
            if j < nr and row[n_data + j] * (1.0 - lam0) > 0.1:
                row[h_ + j] = row[lam + j] * row[h_ + j] + scale * s[j] * e_cv
                row[r_ + j] = row[lam + j] * row[r_ + j] + scale * wi * e_cv2 * s[j] * s[j]

        out[i] = _finish(row, n_reg, i, n, params, cols, yp)
    return out


@numba.njit(cache=True, error_model="numpy")
def summarise(
    state: np.ndarray,
    predictions: np.ndarray,
    w: np.ndarray,
    trusted: np.ndarray,
    owner: np.ndarray,
    groups: int,
    default: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Per group g (a model's output; `owner` gives each updated row's group): the activation-weighted mean of
    the predictions of its updated trusted fields (`default` where there is none), and whether that mean or an
    updated field is not finite."""
    mean = np.empty(groups)
    bad = np.zeros(groups, dtype=np.bool_)
    total = np.zeros(groups)
    weighted = np.zeros(groups)
    for i in range(len(owner)):
        g = owner[i]
        if not math.isfinite(predictions[i]):
            bad[g] = True
        for v in state[i]:
            if not math.isfinite(v):
                bad[g] = True
                break
        if trusted[i]:
            total[g] += w[i]
            weighted[g] += w[i] * predictions[i]
    for g in range(groups):
        mean[g] = weighted[g] / total[g] if total[g] > 0 else default
        if not math.isfinite(mean[g]):
            bad[g] = True
    return mean, bad


@numba.njit(cache=True, error_model="numpy")
def learn_reached(
    states: tuple,
    n_regs: tuple,
    trusteds: tuple,
    starts: np.ndarray,
    w: np.ndarray,
    q: np.ndarray,
    X: np.ndarray,
    Y: np.ndarray,
    params: np.ndarray,
    cols: np.ndarray,
) -> tuple:
    """`gather_reached` then `update_regression` on its block, in one call: the block (state, n_reg, trusted,
    owner, local), top and best, the block's activations and distances, and update_regression's results
    (predictions, pending, s, errors, the number of pending rows)."""
    state, n_reg, trusted, owner, local, top, best = gather_reached(states, n_regs, trusteds, starts, w, params[MIN_W])
    rows = len(owner)
    w_block = np.empty(rows)
    q_block = np.empty(rows)
    for i in range(rows):
        w_block[i] = w[starts[owner[i]] + local[i]]
        q_block[i] = q[starts[owner[i]] + local[i]]
    predictions, pending, s, errors, steps = update_regression(
        state, n_reg, trusted, owner, X, Y, w_block, params, cols
    )
    return (state, n_reg, trusted, owner, local, top, best, w_block, q_block, predictions, pending, s, errors, steps)


@numba.njit(cache=True, error_model="numpy")
def finish_block(
    state: np.ndarray,
    n_reg: np.ndarray,
    trusted: np.ndarray,
    owner: np.ndarray,
    local: np.ndarray,
    X: np.ndarray,
    w: np.ndarray,
    q: np.ndarray,
    predictions: np.ndarray,
    pending: np.ndarray,
    s: np.ndarray,
    errors: np.ndarray,
    ratio4: np.ndarray,
    steps: int,
    params: np.ndarray,
    cols: np.ndarray,
    groups: int,
    default: float,
    states: tuple,
    n_regs: tuple,
    trusteds: tuple,
) -> tuple[np.ndarray, np.ndarray]:
    """After `learn_reached` (and numpy's ratio4 of its errors, when `steps`): `update_metric` of the pending
    rows, `summarise`, and, when every group stays finite, `write_back`. Returns summarise's (mean, bad)."""
    if steps:
        update_metric(state, n_reg, owner, X, w, q, predictions, pending, s, errors, ratio4, params, cols)
    mean, bad = summarise(state, predictions, w, trusted, owner, groups, default)
    for g in range(groups):
        if bad[g]:
            return mean, bad
    write_back(state, n_reg, trusted, owner, local, states, n_regs, trusteds)
    return mean, bad


def _load() -> None:
    """Run the kernels `update` calls once on a one-field block: numba loads (or compiles) them now, at
    import, not inside the first update (the first practice game's time); the kernels they call come with
    them. The argument types are the real calls' (numba compiles once per type: `params` and `columns` are
    read-only there; once per number of models learning together: those of practice, up to 4 experiences
    per update, are loaded here)."""
    n = 1
    width = int(np.max(_COLUMNS_1)) + 3
    params = np.zeros(len(KernelParams._fields))
    params.setflags(write=False)
    for k in range(1, 5):
        states = tuple(np.zeros((1, width)) for _ in range(k))
        n_regs = tuple(np.ones(1, dtype=np.int64) for _ in range(k))
        trusteds = tuple(np.zeros(1, dtype=np.bool_) for _ in range(k))
        X, y = np.zeros((k, n)), np.zeros(k)
        q, starts = distances(states, np.ones(k, dtype=np.int64), X, _COLUMNS_1)
        w = np.zeros(len(q))  # activated below MIN_W = 0: the kernels skip the rows
        (state, n_reg, trusted, owner, local, _, _, w_block, q_block, predictions, pending, s, errors, steps) = (
            learn_reached(states, n_regs, trusteds, starts, w, q, X, y, params, _COLUMNS_1)
        )
        finish_block(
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
            errors[:, 3].copy(),
            steps,
            params,
            _COLUMNS_1,
            k,
            0.0,
            states,
            n_regs,
            trusteds,
        )


_COLUMNS_1 = np.arange(len(NAMES), dtype=np.int64)
_COLUMNS_1.setflags(write=False)
_load()
