"""The receptive fields' incremental update (Vijayakumar, D'Souza & Schaal 2005, section 3 and appendix).

Given a sample and the activations w of the fields it reaches, in this order for each field: its
weighted means; the incremental PLS regression (projection directions U, residual regressions P,
slopes beta, with forgetting); the distance metric D = M^T M by one gradient step on the
leave-one-out (PRESS) cost plus its penalty, optionally with learned learning rates; a new
projection if the last one still cut the error enough; then the forgetting factors anneal.

All fields reached are updated at once: their rows are gathered into one block (axis 0), each
projection axis padded to n_in with `live` marking the projections a field has; the caller writes
the block back only when every number in it is still finite. Everything is in normalised units.
`Settings` holds the config's numbers as plain floats: no pydantic access on the hot path.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .lwpr_config import LWPRConfig
from .lwpr_fields import BlockViews, ReceptiveFields


@dataclass(frozen=True)
class Settings:
    n_in: int
    mask: np.ndarray  # where M may be nonzero: the diagonal, or the upper triangle
    penalty: float  # the config's penalty divided by n_in, as the reference does
    meta: bool
    meta_rate: float
    update_D: bool
    add_threshold: float
    init_lambda: float
    final_lambda: float
    tau_lambda: float
    init_S2: float
    trust_after: float

    @classmethod
    def of(cls, config: LWPRConfig, n_in: int) -> "Settings":
        mask = np.eye(n_in, dtype=bool) if config.diag_only else np.triu(np.ones((n_in, n_in), dtype=bool))
        return cls(n_in, mask, config.penalty / n_in, config.meta, config.meta_rate, config.update_D,
                   config.add_threshold, config.init_lambda, config.final_lambda, config.tau_lambda, config.init_S2,
                   config.trust_after if config.trust_after is not None else 2.0 * n_in)


@dataclass
class FieldUpdate:
    """The updated rows of some fields, not yet written back (`ReceptiveFields.commit`)."""

    rows: np.ndarray
    state: np.ndarray
    n_reg: np.ndarray
    trusted: np.ndarray
    predictions: np.ndarray  # each field's own prediction at the sample after its update

    def finite(self) -> bool:
        return bool(np.isfinite(self.state).all() and np.isfinite(self.predictions).all())


def _at(values: np.ndarray, index: np.ndarray) -> np.ndarray:
    """values[i, index[i]] for each row i."""
    return values[np.arange(len(index)), index]


def _project(x: np.ndarray, U: np.ndarray, P: np.ndarray, used: int) -> tuple[np.ndarray, np.ndarray]:
    """PLS projections of each row's x (shape (A, n)): s_r = U_r . x_r, x_{r+1} = x_r - P_r s_r, for the
    first `used` projections (no row has more); the others are left 0 (the callers mask them out).

    Returns s (A, R) and the residual inputs x_r (A, R, n)."""
    A, R, n = U.shape
    xres = np.zeros((A, R, n))
    s = np.zeros((A, R))
    xres[:, 0] = x
    for j in range(used):
        s[:, j] = (U[:, j] * xres[:, j]).sum(axis=1)
        if j + 1 < used:
            xres[:, j + 1] = xres[:, j] - P[:, j] * s[:, j, None]
    return s, xres


def update_fields(f: ReceptiveFields, rows: np.ndarray, x: np.ndarray, y: float, w: np.ndarray, dwdq: np.ndarray,
                  ddwdqdq: np.ndarray, st: Settings) -> FieldUpdate:
    """The fields in `rows` updated with sample (x, y) at activations w (f itself is not changed)."""
    return update_block(f.state[rows], f.views, rows, f.n_reg[rows].copy(), f.trusted[rows].copy(), x, y, w, dwdq,
                        ddwdqdq, st)


def update_block(block: np.ndarray, views: Callable[[np.ndarray], BlockViews], rows: np.ndarray,
                 n_reg: np.ndarray, trusted: np.ndarray, x: np.ndarray, y: float | np.ndarray, w: np.ndarray,
                 dwdq: np.ndarray, ddwdqdq: np.ndarray, st: Settings) -> FieldUpdate:
    """Fields gathered into `block` (rows of state, changed in place; `n_reg`, `trusted` theirs) updated at
    activations w with sample (x, y): one sample for all, or one per row (x (A, n), y (A,)), so the fields
    of many models update in one pass. Every operation is row by row: a row's numbers do not depend on
    the other rows in the block."""
    b = views(block)
    live = np.arange(st.n_in)[None, :] < n_reg[:, None]

    ymz, xmz = _update_means(b, x, y, w)
    yp, e_cv, e, s = _update_regression(b, n_reg, live, xmz, ymz, w, st)
    trusted |= b.n_data[:, 0] > st.trust_after
    if st.update_D:
        _update_metric(b, n_reg, live, x, w, dwdq, ddwdqdq, e_cv, e, s, st)
    _add_projections(b, n_reg, st)
    live = np.arange(st.n_in)[None, :] < n_reg[:, None]
    np.copyto(b.n_data, b.n_data * b.lam + 1.0, where=live)
    np.copyto(b.lam, st.tau_lambda * b.lam + st.final_lambda * (1.0 - st.tau_lambda), where=live)

    return FieldUpdate(rows, block, n_reg, trusted, yp + b.beta0)


def _update_means(b, x: np.ndarray, y: float, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    remembered = b.sum_w[:, 0] * b.lam[:, 0]
    inv = 1.0 / (remembered + w)
    b.mean_x[:] = (remembered[:, None] * b.mean_x + w[:, None] * x) * inv[:, None]
    xmz = x - b.mean_x
    b.var_x[:] = (remembered[:, None] * b.var_x + w[:, None] * xmz * xmz) * inv[:, None]
    b.beta0[:] = (remembered * b.beta0 + w * y) * inv
    return y - b.beta0, xmz


def _update_regression(b, n_reg: np.ndarray, live: np.ndarray, xmz: np.ndarray, ymz: np.ndarray, w: np.ndarray,
                       st: Settings) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Incremental PLS; returns (prediction, leave-one-out error, error after the update, projections)."""
    last = n_reg - 1
    lam = b.lam
    live3 = live[:, :, None]
    # residual inputs and projections before this sample moves anything
    R = int(n_reg.max()) if len(n_reg) else 0  # the projections any row has
    s, xres = _project(xmz, b.U, b.P, R)
    s *= live
    # e_cv[:, j]: the residual after j+1 projections, predicted without this sample (leave-one-out)
    e_cv = ymz[:, None] - np.cumsum(b.beta * s, axis=1)
    np.copyto(b.sum_w, b.sum_w * lam + w[:, None], where=live)
    target = np.empty_like(e_cv)
    target[:, 0] = ymz
    target[:, 1:] = e_cv[:, :-1]

    # projection directions forget more slowly than the regressions on them
    np.copyto(b.SXresYres, b.SXresYres * (0.9 + 0.1 * lam)[:, :, None] + (w[:, None] * target)[:, :, None] * xres,
              where=live3)
    sxy = b.SXresYres
    norm2 = np.square(sxy).sum(axis=2)
    fine = live & (norm2 > 1e-24)  # keep the old direction while its statistics are still all but zero
    np.copyto(b.U, sxy / np.sqrt(norm2)[:, :, None], where=fine[:, :, None])

    ws = w[:, None] * s
    np.copyto(b.SSs2, lam * b.SSs2 + ws * s, where=live)
    np.copyto(b.SSYres, lam * b.SSYres + target * ws, where=live)
    np.copyto(b.SSXres, lam[:, :, None] * b.SSXres + ws[:, :, None] * xres, where=live3)
    np.copyto(b.beta, b.SSYres / b.SSs2, where=live)
    np.copyto(b.P, b.SSXres / b.SSs2[:, :, None], where=live3)
    b.SSp[:] = _at(lam, last) * b.SSp + np.where(live, ws * ws / b.SSs2, 0.0).sum(axis=1)

    s = _project(xmz, b.U, b.P, R)[0]
    s *= live
    # the last projection predicts only once it has seen 2 * n_in (weighted) samples
    used = np.where(_at(b.n_data, last) > 2 * st.n_in, n_reg, last)
    yp = (b.beta * s * (np.arange(st.n_in)[None, :] < used[:, None])).sum(axis=1)
    e_cv_used = np.where(used > 0, _at(e_cv, np.maximum(used - 1, 0)), ymz)
    e = ymz - yp
    stats = b.n_data[:, 0] * (1.0 - lam[:, 0]) > 0.1
    np.copyto(b.sum_e2, b.sum_e2 * _at(lam, last) + w * e * e, where=stats)
    np.copyto(b.sum_e_cv2, b.sum_e_cv2 * lam + w[:, None] * e_cv * e_cv, where=stats[:, None] & live)
    return yp, e_cv_used, e, s


def _update_metric(b, n_reg: np.ndarray, live: np.ndarray, x: np.ndarray, w: np.ndarray, dwdq: np.ndarray,
                   ddwdqdq: np.ndarray, e_cv: np.ndarray, e: np.ndarray, s: np.ndarray, st: Settings) -> None:
    """One (meta-)gradient step of M on the leave-one-out cost J = E/W + penalty * sum(D^2)."""
    lam = b.lam
    ok = live & (b.n_data * (1.0 - lam[:, :1]) > 0.1)  # projections with enough data for their derivative terms
    step = ok[:, 0]  # fields with enough data for any step
    if not step.any():
        return
    Ps = np.where(ok, s / b.SSs2, 0.0)
    Pse = e[:, None] * Ps
    h = w * (Ps * s).sum(axis=1)
    W = b.sum_w[:, 0]
    last = n_reg - 1
    E = _at(b.sum_e_cv2, np.maximum(np.where(_at(b.n_data, last) > 2 * st.n_in, last, last - 1), 0))
    # while the fit is still far better than its leave-one-out error, the gradient is not to be trusted
    transient = np.minimum(1.0, (b.sum_e2 / (E + 1e-10)) ** 4)
    e_cv2 = e_cv * e_cv
    dJ1dw = (-E / W + e_cv2 - (2.0 * Pse * b.H + 2.0 * Ps * Ps * b.r).sum(axis=1)) / W
    wW = w / W

    mask = st.mask
    M, D, alpha = b.M, b.D, b.alpha
    dx = x - b.c
    dqdM = 2.0 * (M * dx[:, None, :]).sum(axis=2)[:, :, None] * dx[:, None, :]
    dwdM = dqdM * dwdq[:, None, None]
    dJdM = np.where(mask, (wW * 4.0 * st.penalty)[:, None, None] * (M @ D) + dJ1dw[:, None, None] * dwdM, 0.0)
    tr = transient[:, None, None]
    cell = mask & step[:, None, None]  # the entries of M that take a step

    if st.meta:
        sPse = (s * Pse).sum(axis=1)
        ddJ1dwdw = (2.0 * (e * e * h / w - e_cv2 / W) + E / (W * W)
                    + (4.0 * (Pse / W[:, None] + Ps * sPse[:, None]) * b.H).sum(axis=1)) / W
        M2 = M * M
        ddJ2dMdM = 4.0 * st.penalty * (np.diagonal(D, axis1=1, axis2=2)[:, None, :] + M2.sum(axis=2)[:, :, None] + M2)
        ddwdMdM = ddwdqdq[:, None, None] * dqdM * dqdM + 2.0 * dwdq[:, None, None] * (dx * dx)[:, None, :]
        ddJdMdM = (wW[:, None, None] * ddJ2dMdM + dJ1dw[:, None, None] * ddwdMdM
                   + ddJ1dwdw[:, None, None] * dwdM * dwdM)
        # incremental delta-bar-delta (Sutton 1992) with the reference's clipping
        rate_step = np.clip(st.meta_rate * tr * dJdM * b.h_meta, -0.1, 0.1)
        np.copyto(b.b, np.clip(b.b - rate_step, -10.0, 10.0), where=cell)
        np.copyto(alpha, np.exp(b.b), where=cell)
        decay = np.maximum(0.0, 1.0 - alpha * ddJdMdM * tr)
        np.copyto(b.h_meta, b.h_meta * decay - alpha * tr * dJdM, where=cell)

    delta = alpha * tr * dJdM
    largest = np.where(mask, np.abs(M), 0.0).max(axis=(1, 2))
    too_big = cell & (delta > 0.1 * largest[:, None, None])  # a step that would widen the field too fast
    np.copyto(alpha, 0.5 * alpha, where=too_big)
    M -= np.where(cell & ~too_big, delta, 0.0)
    D[:] = np.swapaxes(M, 1, 2) @ M

    trace = ok & step[:, None]
    scale = (w / (1.0 - h) * transient)[:, None]
    np.copyto(b.H, lam * b.H + scale * s * e_cv[:, None], where=trace)
    np.copyto(b.r, lam * b.r + scale * w[:, None] * e_cv2[:, None] * s * s, where=trace)


def _add_projections(b, n_reg: np.ndarray, st: Settings) -> None:
    """A field gains a projection when its last one cut the leave-one-out error below add_threshold of the
    one before, once that projection has seen nearly all the field's data."""
    grow = np.flatnonzero(n_reg < st.n_in)
    if len(grow) == 0:
        return
    last, before = n_reg[grow] - 1, n_reg[grow] - 2
    mse_last = _at(b.sum_e_cv2[grow], last) / _at(b.sum_w[grow], last) + 1e-10
    mse_before = _at(b.sum_e_cv2[grow], before) / _at(b.sum_w[grow], before) + 1e-10
    n_last = _at(b.n_data[grow], last)
    add = ((mse_last < st.add_threshold * mse_before) & (n_last > 0.99 * b.n_data[grow, 0])
           & (n_last * (1.0 - _at(b.lam[grow], last)) > 0.5))
    for i in grow[add]:
        j = int(n_reg[i])
        b.SSs2[i, j] = st.init_S2
        b.U[i, j] = 0.0
        b.U[i, j, j] = 1.0
        b.P[i, j] = 0.0
        b.P[i, j, j] = 1.0
        b.sum_w[i, j] = 1e-10
        b.lam[i, j] = st.init_lambda
        b.SSp[i] = 0.0
        n_reg[i] = j + 1
