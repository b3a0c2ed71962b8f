"""RFWR's update written field by field with plain NumPy, straight from the equations and
separately from :mod:`lab.learners.rfwr.engine`: the benchmark baseline and an independent
check of the vectorised engine in the tests (``model.engine = "reference"`` selects it). Like
:mod:`lab.learners.rfwr.engine` it takes the model's settings and fields explicitly.
"""

from __future__ import annotations

import math
from types import SimpleNamespace
from typing import TYPE_CHECKING

import numpy as np

from lab.learners.rfwr import kernels
from lab.learners.rfwr.constants import LOG_ALPHA_BOUNDS, MAX_LEVERAGE, P_INIT, STEP_GUARD, VIF_MAX, W_ACTIVE
from lab.learners.rfwr.layout import create_field, create_or_prune

if TYPE_CHECKING:
    from lab.learners.rfwr.layout import Fields
    from lab.learners.rfwr.settings import Settings


def step(settings: Settings, fields: Fields, xn: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The same update as :func:`lab.learners.rfwr.engine.step`, one field at a time."""
    K = fields.count
    m = settings.n_out
    if K == 0:
        create_field(settings, fields, xn, y, None)
        return np.zeros(m)
    w_all = np.zeros(K)
    rows = []
    for k in range(K):
        f = settings.layout.row(fields.rows[k])
        dist = xn - f.c
        Md = f.M @ dist
        w_all[k] = kernels.weight(settings.kernel, np.array(Md @ Md))
        rows.append((f, dist, Md))
    num, den = np.zeros(m), 0.0
    for k in range(K):
        f = rows[k][0]
        if w_all[k] > W_ACTIVE and f.trust == 1.0:
            num += w_all[k] * (f.b0 + (xn - f.mean) @ f.beta)
            den += w_all[k]
    pred = num / den if den > 0 else np.zeros(m)
    for k in range(K):
        if w_all[k] > W_ACTIVE:
            f, dist, Md = rows[k]
            _update_field(settings, f, float(w_all[k]), dist, Md, xn, y)
    create_or_prune(settings, fields, xn, y, w_all)
    return pred


def _update_field(settings: Settings, f: SimpleNamespace, w: float, dist: np.ndarray, Md: np.ndarray,
                  xn: np.ndarray, y: np.ndarray) -> None:
    n, m = settings.n_in, settings.n_out
    lam = float(f.lam)
    W_old = float(f.W)
    H, R = f.HR[:, :m], f.HR[:, m:]
    dx = xn - f.mean
    dy = y - f.b0
    e_cv = y - (f.b0 + dx @ f.beta)  # a-priori error: y minus the field's prediction
    W_new = lam * W_old + w
    f.mean[...] = f.mean + w / W_new * dx
    f.b0[...] = f.b0 + w / W_new * dy
    f.W[...] = W_new
    s = 1.0 - w / W_new  # = λ W_old / W_new
    f.S[...] = lam * f.S + w * s * dx**2
    x_t = math.sqrt(s) * dx
    y_t = math.sqrt(s) * e_cv  # RLS error of the scaled, centred sample
    Px = f.P @ x_t
    inv_den = 1.0 / (lam / w + x_t @ Px)
    f.P[...] = (f.P - np.outer(Px, Px) * inv_den) / lam
    for i in range(n):  # the wind-up guard
        if f.P[i, i] > P_INIT:
            shrink = math.sqrt(P_INIT / f.P[i, i])
            f.P[i, :] *= shrink
            f.P[:, i] *= shrink
    # The gain w P_new x̃ equals P_old x̃ / (λ/w + x̃ᵀ P_old x̃); this form avoids P_new's
    # cancellation error while P still holds the 1e10 prior.
    f.beta[...] = f.beta + np.outer(Px * inv_den, y_t)
    x_c = xn - f.mean
    h = w * (x_c @ f.P @ x_c + 1.0 / W_new)
    use = W_old >= settings.stats_from and h <= MAX_LEVERAGE
    H[...] = lam * H
    R[...] = lam * R
    f.E[...] = lam * f.E
    WJ_new = lam * float(f.WJ)
    z = np.append(x_c, 1.0)
    ee = float(e_cv @ e_cv)
    if use:
        f.E[...] = f.E + w * e_cv**2
        WJ_new += w
        if settings.update_D and WJ_new >= settings.learn_from:
            Pz = np.append(f.P @ x_c, 1.0 / W_new)
            r_post = e_cv * (1.0 - h)
            dJdw = (ee - 2.0 * Pz @ H @ r_post - 2.0 * Pz @ R @ Pz - f.E.sum() / WJ_new) / WJ_new
            _metric_step(settings, f, w, dist, Md, dJdw, float(f.E.sum()), ee, WJ_new)
        H[...] = H + w / (1.0 - h) * np.outer(z, e_cv)
        R[...] = R + w * w * ee / (1.0 - h) * np.outer(z, z)
    f.WJ[...] = WJ_new
    f.lam[...] = settings.tau_lambda * lam + settings.lambda_final * (1.0 - settings.tau_lambda)
    f.count[...] = f.count + 1.0
    vif = max(f.P[i, i] * f.S[i] for i in range(n))
    f.trust[...] = float(WJ_new > 0 and vif <= VIF_MAX)


def _metric_step(settings: Settings, f: SimpleNamespace, w: float, dist: np.ndarray, Md: np.ndarray,
                 dJdw: float, E_sum: float, e2: float, WJ: float) -> None:
    n = settings.n_in
    if settings.kernel == "gaussian":
        dwdq, d2wdq2 = -0.5 * w, 0.25 * w
    else:
        dwdq, d2wdq2 = -0.5 * math.sqrt(w), 0.125
    pen = 4.0 * settings.penalty / n * w / WJ
    MD = f.M @ f.D
    grad = np.zeros((n, n))
    for r in range(n):
        for col in range(n):
            if settings.mask[r, col]:
                grad[r, col] = dJdw * dwdq * 2.0 * Md[r] * dist[col] + pen * MD[r, col]
    if settings.meta:
        f.loga[...] = np.clip(f.loga - settings.meta_rate * grad * f.hm, *LOG_ALPHA_BOUNDS)
    step = -np.exp(f.loga) * grad
    if np.max(np.abs(step)) > STEP_GUARD * np.max(np.abs(f.M)):
        f.loga[...] = f.loga - math.log(2.0)
        step[...] = 0.0
    f.M[...] = f.M + step
    f.D[...] = f.M.T @ f.M
    if settings.meta:
        d2Jdw2 = 2.0 * E_sum / WJ**3 - 2.0 * e2 / WJ**2
        curv = np.zeros((n, n))
        for r in range(n):
            row_sq = float(f.M[r] @ f.M[r])
            for col in range(n):
                if settings.mask[r, col]:
                    dq = 2.0 * Md[r] * dist[col]
                    d2w = d2wdq2 * dq**2 + dwdq * 2.0 * dist[col] ** 2
                    pen2 = f.D[col, col] + row_sq + f.M[r, col] ** 2
                    curv[r, col] = d2Jdw2 * (dwdq * dq) ** 2 + dJdw * d2w + pen * pen2
        f.hm[...] = f.hm * np.maximum(1.0 - np.exp(f.loga) * curv, 0.0) + step
