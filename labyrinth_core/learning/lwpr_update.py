"""One receptive field's incremental update (Vijayakumar, D'Souza & Schaal 2005, section 3 and appendix).

Given a sample's activation w of field k, in this order: the field's weighted means; the
incremental PLS regression (projection directions U, residual regressions P, slopes beta, with
forgetting); the distance metric D = M^T M by one gradient step on the leave-one-out (PRESS)
cost plus its penalty, optionally with learned learning rates; then a new projection if the last
one still cut the error enough; then the forgetting factors anneal.

Everything is in normalised units and works on views of the field's rows, so it runs in place.
`Settings` holds the config's numbers as plain floats: no pydantic access on the hot path.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .lwpr_config import LWPRConfig
from .lwpr_fields import ReceptiveFields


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


def project(x: np.ndarray, U: np.ndarray, P: np.ndarray) -> np.ndarray:
    """The PLS projections s_r of x: s_r = U_r . x_r, x_{r+1} = x_r - P_r s_r."""
    s = np.empty(len(U))
    xr = x.copy()
    for j in range(len(U)):
        s[j] = U[j] @ xr
        xr -= P[j] * s[j]
    return s


def update_field(f: ReceptiveFields, k: int, x: np.ndarray, y: float, w: float, dwdq: float, ddwdqdq: float,
                 st: Settings) -> float:
    """Update field k with sample (x, y) at activation w; return the field's own prediction at x after it."""
    ymz, xmz = _update_means(f, k, x, y, w)
    yp, e_cv, e, s = _update_regression(f, k, xmz, ymz, w, st)
    if st.update_D:
        _update_metric(f, k, x, w, dwdq, ddwdqdq, e_cv, e, s, st)
    _maybe_add_projection(f, k, st)
    n_reg = int(f.n_reg[k])
    lam = f.lam[k, :n_reg]
    f.n_data[k, :n_reg] = f.n_data[k, :n_reg] * lam + 1.0
    lam *= st.tau_lambda
    lam += st.final_lambda * (1.0 - st.tau_lambda)
    f.touch(k)
    return yp


def _update_means(f: ReceptiveFields, k: int, x: np.ndarray, y: float, w: float) -> tuple[float, np.ndarray]:
    remembered = f.sum_w[k, 0] * f.lam[k, 0]
    inv = 1.0 / (remembered + w)
    mean_x = f.mean_x[k]
    mean_x[:] = (remembered * mean_x + w * x) * inv
    xmz = x - mean_x
    f.var_x[k] = (remembered * f.var_x[k] + w * xmz * xmz) * inv
    f.beta0[k] = (remembered * f.beta0[k] + w * y) * inv
    return y - f.beta0[k], xmz


def _update_regression(f: ReceptiveFields, k: int, xmz: np.ndarray, ymz: float, w: float,
                       st: Settings) -> tuple[float, float, float, np.ndarray]:
    """Incremental PLS; returns (prediction, leave-one-out error, error after the update, projections)."""
    n_reg = int(f.n_reg[k])
    U, P, beta = f.U[k, :n_reg], f.P[k, :n_reg], f.beta[k, :n_reg]
    lam = f.lam[k, :n_reg]
    # residual inputs and projections before this sample moves anything
    xres = np.empty((n_reg, st.n_in))
    s = np.empty(n_reg)
    xres[0] = xmz
    for j in range(n_reg):
        s[j] = U[j] @ xres[j]
        if j + 1 < n_reg:
            xres[j + 1] = xres[j] - P[j] * s[j]
    # e_cv[j]: the residual after j+1 projections, predicted without this sample (leave-one-out)
    e_cv = ymz - np.cumsum(beta * s)
    f.sum_w[k, :n_reg] = f.sum_w[k, :n_reg] * lam + w
    target = np.empty(n_reg)
    target[0] = ymz
    target[1:] = e_cv[:-1]

    # projection directions forget more slowly than the regressions on them
    sxy = f.SXresYres[k, :n_reg]
    sxy *= (0.9 + 0.1 * lam)[:, None]
    sxy += (w * target)[:, None] * xres
    norm2 = np.square(sxy).sum(axis=1)
    fine = norm2 > 1e-24  # keep the old direction while its statistics are still all but zero
    U[fine] = sxy[fine] / np.sqrt(norm2[fine])[:, None]

    ws = w * s
    SSs2 = f.SSs2[k, :n_reg]
    SSs2 *= lam
    SSs2 += ws * s
    SSYres = f.SSYres[k, :n_reg]
    SSYres *= lam
    SSYres += target * ws
    SSXres = f.SSXres[k, :n_reg]
    SSXres *= lam[:, None]
    SSXres += ws[:, None] * xres
    beta[:] = SSYres / SSs2
    P[:] = SSXres / SSs2[:, None]
    f.SSp[k] = lam[-1] * f.SSp[k] + float((ws * ws / SSs2).sum())

    s = project(xmz, U, P)
    used = f.projections_used(k)
    yp = float(beta[:used] @ s[:used])
    e_cv_used = float(e_cv[used - 1]) if used else ymz
    e = ymz - yp
    if f.n_data[k, 0] * (1.0 - f.lam[k, 0]) > 0.1:
        f.sum_e2[k] = f.sum_e2[k] * lam[-1] + w * e * e
        sum_e_cv2 = f.sum_e_cv2[k, :n_reg]
        sum_e_cv2 *= lam
        sum_e_cv2 += w * e_cv * e_cv
    if f.n_data[k, 0] > st.trust_after:
        f.trusted[k] = True
    return yp + f.beta0[k], e_cv_used, e, s


def _update_metric(f: ReceptiveFields, k: int, x: np.ndarray, w: float, dwdq: float, ddwdqdq: float, e_cv: float,
                   e: float, s: np.ndarray, st: Settings) -> None:
    """One (meta-)gradient step of M on the leave-one-out cost J = E/W + penalty * sum(D^2)."""
    n_reg = int(f.n_reg[k])
    n_data, lam = f.n_data[k, :n_reg], f.lam[k, :n_reg]
    ok = n_data * (1.0 - f.lam[k, 0]) > 0.1  # projections with enough data for their derivative terms
    if not ok[0]:
        return
    SSs2, H, r = f.SSs2[k, :n_reg], f.H[k, :n_reg], f.r[k, :n_reg]
    Ps = np.where(ok, s / SSs2, 0.0)
    Pse = e * Ps
    h = w * float(Ps @ s)
    W = f.sum_w[k, 0]
    sum_e_cv2 = f.sum_e_cv2[k]
    if n_reg == 1:
        E = sum_e_cv2[0]
    else:
        E = sum_e_cv2[n_reg - 1] if n_data[n_reg - 1] > 2 * st.n_in else sum_e_cv2[n_reg - 2]
    # while the fit is still far better than its leave-one-out error, the gradient is not to be trusted
    transient = min(1.0, (f.sum_e2[k] / (E + 1e-10)) ** 4)
    e_cv2 = e_cv * e_cv
    dJ1dw = (-E / W + e_cv2 - float(2.0 * (Pse @ H) + 2.0 * (Ps * Ps) @ r)) / W
    wW = w / W

    mask = st.mask
    M, D, alpha = f.M[k], f.D[k], f.alpha[k]
    dx = x - f.c[k]
    dqdM = 2.0 * np.outer(M @ dx, dx)
    dwdM = dqdM * dwdq
    dJdM = np.where(mask, wW * 4.0 * st.penalty * (M @ D) + dJ1dw * dwdM, 0.0)

    if st.meta:
        sPse = float(s @ Pse)
        ddJ1dwdw = (2.0 * (e * e * h / w - e_cv2 / W) + E / (W * W) + float(4.0 * (Pse / W + Ps * sPse) @ H)) / W
        M2 = M * M
        ddJ2dMdM = 4.0 * st.penalty * (np.diag(D)[None, :] + M2.sum(axis=1)[:, None] + M2)
        ddwdMdM = ddwdqdq * dqdM * dqdM + 2.0 * dwdq * (dx * dx)[None, :]
        ddJdMdM = wW * ddJ2dMdM + dJ1dw * ddwdMdM + ddJ1dwdw * dwdM * dwdM
        # incremental delta-bar-delta (Sutton 1992) with the reference's clipping
        b, h_meta = f.b[k], f.h_meta[k]
        step = np.clip(st.meta_rate * transient * dJdM * h_meta, -0.1, 0.1)
        b[mask] = np.clip(b - step, -10.0, 10.0)[mask]
        alpha[mask] = np.exp(b[mask])
        decay = np.maximum(0.0, 1.0 - alpha * ddJdMdM * transient)
        h_meta[mask] = (h_meta * decay - alpha * transient * dJdM)[mask]

    delta = alpha * transient * dJdM
    too_big = mask & (delta > 0.1 * np.abs(M[mask]).max())  # a step that would widen the field too fast
    alpha[too_big] *= 0.5
    M -= np.where(too_big | ~mask, 0.0, delta)
    D[:] = M.T @ M

    H[ok] = (lam * H + (w / (1.0 - h)) * s * e_cv * transient)[ok]
    r[ok] = (lam * r + (w * w * e_cv2 / (1.0 - h)) * s * s * transient)[ok]


def _maybe_add_projection(f: ReceptiveFields, k: int, st: Settings) -> None:
    """Add a projection when the last one cut the leave-one-out error below add_threshold of the one before."""
    n_reg = int(f.n_reg[k])
    if n_reg >= st.n_in:
        return
    sum_e_cv2, sum_w, n_data, lam = f.sum_e_cv2[k], f.sum_w[k], f.n_data[k], f.lam[k]
    mse_last = sum_e_cv2[n_reg - 1] / sum_w[n_reg - 1] + 1e-10
    mse_before = sum_e_cv2[n_reg - 2] / sum_w[n_reg - 2] + 1e-10
    if (mse_last < st.add_threshold * mse_before and n_data[n_reg - 1] > 0.99 * n_data[0]
            and n_data[n_reg - 1] * (1.0 - lam[n_reg - 1]) > 0.5):
        f.SSs2[k, n_reg] = st.init_S2
        f.U[k, n_reg] = 0.0
        f.U[k, n_reg, n_reg] = 1.0
        f.P[k, n_reg] = 0.0
        f.P[k, n_reg, n_reg] = 1.0
        f.sum_w[k, n_reg] = 1e-10
        f.lam[k, n_reg] = st.init_lambda
        f.n_reg[k] = n_reg + 1
        f.SSp[k] = 0.0
