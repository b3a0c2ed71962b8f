"""RFWR's update, vectorised: one sample updates all active receptive fields at once, with one
gather of their rows from the packed state, array operations over the fields, and one
scatter back (the ``"vectorized"`` engine of an :class:`~lab.learners.rfwr.RFWR`; the
compiled one, :mod:`lab.learners.rfwr.compiled`, is the default).

The functions work on an RFWR's fields (:class:`~lab.learners.rfwr.layout.Fields`, rows laid
out by :class:`~lab.learners.rfwr.layout.Layout`) and its
:class:`~lab.learners.rfwr.settings.Settings`, both passed explicitly; inputs are already
scaled (``xn = x / norm_in``). :mod:`lab.learners.rfwr.reference` computes the same update
field by field, straight from the equations.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from lab.learners.rfwr import kernels
from lab.learners.rfwr.constants import LOG_ALPHA_BOUNDS, MAX_LEVERAGE, P_INIT, STEP_GUARD, VIF_MAX, W_ACTIVE
from lab.learners.rfwr.layout import create_field, create_or_prune

if TYPE_CHECKING:
    from lab.learners.rfwr.layout import Fields
    from lab.learners.rfwr.settings import Settings


def step(settings: Settings, fields: Fields, xn: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Learn the scaled sample ``(xn, y)``; return the prediction made before learning it."""
    K = fields.count
    if K == 0:
        create_field(settings, fields, xn, y, None)
        return np.zeros(settings.n_out)
    n = settings.n_in
    sl = settings.layout.slices
    Sk = fields.rows[:K]
    d_all = xn - Sk[:, sl["c"]]
    Md_all = np.matmul(Sk[:, sl["M"]].reshape(K, n, n), d_all[:, :, None])[:, :, 0]
    w_all = kernels.weight(settings.kernel, np.einsum("ki,ki->k", Md_all, Md_all))
    active = np.flatnonzero(w_all > W_ACTIVE)
    pred = np.zeros(settings.n_out)
    if active.size:
        block = Sk.take(active, axis=0)  # one gather, one scatter: the update works on it
        pred = _update_block(settings, block, w_all.take(active), d_all.take(active, axis=0),
                             Md_all.take(active, axis=0), xn, y)
        Sk[active] = block
    create_or_prune(settings, fields, xn, y, w_all)
    return pred


def _update_block(settings: Settings, B: np.ndarray, w: np.ndarray, d: np.ndarray, Md: np.ndarray,
                  xn: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Update the k active fields held in the rows of ``B`` in place; return the model's
    prediction before the update. ``d = x − c`` and ``Md = M d`` per field."""
    n, m = settings.n_in, settings.n_out
    k = w.shape[0]
    lay = settings.layout
    sl, col = lay.slices, lay.col
    W_old = B[:, col["W"]].copy()
    lam = B[:, col["lam"]].copy()
    mean = B[:, sl["mean"]]
    b0 = B[:, sl["b0"]]
    P = B[:, sl["P"]].reshape(k, n, n)
    beta = B[:, sl["beta"]].reshape(k, n, m)

    # Prediction before the update, over the trustworthy fields (trust is 1.0 or 0.0).
    d0 = xn - mean
    y_k = b0 + np.matmul(d0[:, None, :], beta)[:, 0, :]
    wt = w * B[:, col["trust"]]
    wsum = wt.sum()
    pred = wt @ y_k / wsum if wsum > 0 else np.zeros(m)
    e_cv = y - y_k  # each field's a-priori error: its leave-one-out error for this sample

    # Forget: W, WJ, S, E, H and R all decay by λ (one operation on the contiguous group).
    B[:, lay.decayed] *= lam[:, None]
    # Forgetting means; s = λW_old/W_new = 1 − w/W_new.
    W_new = B[:, col["W"]] + w
    r = w / W_new
    s = 1.0 - r
    delta = np.empty((k, n + m))
    delta[:, :n] = d0
    np.subtract(y, b0, out=delta[:, n:])
    B[:, lay.mean_b0] += r[:, None] * delta
    B[:, sl["S"]] += (w * s)[:, None] * (d0 * d0)

    # Weighted RLS on x̃ = √s (x − mean_old) with error √s e_cv: P⁻¹ and the cross term
    # then accumulate exactly the forgotten, weighted, centred scatter (adding a point of
    # weight w to a group of weight λW_old adds w·s·(x − mean_old)(x − mean_old)ᵀ), so β is
    # the exact weighted least-squares slope. REFERENCES' x − mean_new differs by √s per
    # sample, which under-weights each field's first samples.
    rs = np.sqrt(s)
    xt = rs[:, None] * d0
    Px = np.matmul(P, xt[:, :, None])  # (k, n, 1)
    xPx = np.matmul(xt[:, None, :], Px)[:, 0, 0]
    inv_den = 1.0 / (lam / w + xPx)
    P -= (Px * Px.transpose(0, 2, 1)) * inv_den[:, None, None]  # exactly symmetric
    P /= lam[:, None, None]
    # Wind-up guard: along directions the data never excite (an input that is constant
    # within a field), dividing by λ grows P without bound (×e every 1/(1 − λ) updates,
    # to overflow in a long run). Such rows and columns are scaled back so that no
    # diagonal entry exceeds its initial 1e10 (a congruence, so P stays symmetric
    # positive definite). Our choice; the references are silent.
    diag_P = B[:, sl["P"]][:, :: n + 1]
    if (diag_P > P_INIT).any():
        scale = np.sqrt(np.minimum(1.0, P_INIT / diag_P))
        P *= scale[:, :, None] * scale[:, None, :]
    gain = Px[:, :, 0] * inv_den[:, None]  # = w P_new x̃
    beta += gain[:, :, None] * (rs[:, None] * e_cv)[:, None, :]

    # Leverage of the sample in the field's model with offset, at the new mean:
    # z = [x − mean_new; 1] = [s d0; 1] and Gram = blockdiag(P⁻¹, W_new), so
    # h = w zᵀ Gram⁻¹ z = r + s x̃ᵀP_old x̃ / (λ/w + x̃ᵀP_old x̃) and, without cancellation,
    # 1 − h = s (λ/w) / (λ/w + x̃ᵀP_old x̃). Then y − ŷ_new(x) = e_cv (1 − h) exactly.
    one_minus_h = s * lam * inv_den / w
    use = (W_old >= settings.stats_from) & (one_minus_h >= 1.0 - MAX_LEVERAGE)
    uw = w * use
    z = np.empty((k, n + 1))
    np.multiply(s[:, None], d0, out=z[:, :n])
    z[:, n] = 1.0
    e_sq = e_cv * e_cv
    e2 = e_sq.sum(axis=1)
    E = B[:, sl["E"]]
    E += uw[:, None] * e_sq
    WJ_new = B[:, col["WJ"]] + uw
    HR = B[:, sl["HR"]].reshape(k, n + 1, m + n + 1)  # the other samples' H, R (decayed)

    if settings.update_D:
        learn = use & (WJ_new >= settings.learn_from)
        if learn.any():
            Pz = np.empty((k, n + 1))
            np.multiply((rs / w)[:, None], gain, out=Pz[:, :n])  # P_new (x − mean_new)
            Pz[:, n] = 1.0 / W_new
            _metric_step(settings, B, learn, w, d, Md, e_cv, e2, one_minus_h, Pz, HR, E, WJ_new)

    c1 = uw / one_minus_h
    rhs = np.empty((k, m + n + 1))
    np.multiply(c1[:, None], e_cv, out=rhs[:, :m])
    np.multiply((c1 * w * e2)[:, None], z, out=rhs[:, m:])
    HR += z[:, :, None] * rhs[:, None, :]
    B[:, col["W"]] = W_new
    B[:, col["WJ"]] = WJ_new
    B[:, col["lam"]] = settings.tau_lambda * lam + settings.lam_step
    B[:, col["trust"]] = (WJ_new > 0) & ((diag_P * B[:, sl["S"]]).max(axis=1) <= VIF_MAX)
    B[:, col["count"]] += 1.0
    return pred


def _metric_step(settings: Settings, B: np.ndarray, learn: np.ndarray, w: np.ndarray, d: np.ndarray,
                 Md: np.ndarray, e_cv: np.ndarray, e2: np.ndarray, one_minus_h: np.ndarray,
                 Pz: np.ndarray, HR: np.ndarray, E: np.ndarray, WJ_new: np.ndarray) -> None:
    """One guarded gradient step on M for the fields flagged in ``learn`` (vectorised)."""
    n, m = settings.n_in, settings.n_out
    k = w.shape[0]
    sl = settings.layout.slices
    M = B[:, sl["M"]].reshape(k, n, n)
    D = B[:, sl["D"]].reshape(k, n, n)
    # ∂J/∂w of this sample (derivation at the end of this module); HR holds the other samples'
    # statistics, E and WJ include this one.
    WJ = np.where(learn, WJ_new, 1.0)
    u = np.matmul(Pz[:, None, :], HR)[:, 0, :]  # (Pz)ᵀ [H | R]
    tH = np.einsum("km,km->k", u[:, :m], e_cv) * one_minus_h  # (Pz)ᵀ H r, r = e_cv (1 − h)
    tR = np.einsum("ki,ki->k", u[:, m:], Pz)  # (Pz)ᵀ R (Pz)
    E_sum = E.sum(axis=1)
    dJdw = (e2 - 2.0 * tH - 2.0 * tR - E_sum / WJ) / WJ * learn
    # ∂w/∂M = dw/dq · ∂q/∂M with q = dᵀMᵀMd, ∂q/∂M_rl = 2 (Md)_r d_l. The penalty
    # (γ/n) Σ D_ij² has ∂/∂M = (4γ/n) M D; writing J = Σ_i (w_i/W)[L_i + (γ/n) Σ D_ij²]
    # (the weights sum to W), each sample carries the share w/W of it, so one pass over
    # the field's data applies the penalty once, as it does the data term.
    dwdq, d2wdq2 = kernels.derivatives(settings.kernel, w)
    dqdM = (2.0 * Md[:, :, None] * d[:, None, :]).reshape(k, n * n)
    pen = (4.0 * settings.penalty / n) * w / WJ * learn
    # Flat (k, n²) views of M and its rate: one-axis reductions are several times faster.
    M_flat = B[:, sl["M"]]
    loga_flat = B[:, sl["loga"]]
    grad = (dJdw * dwdq)[:, None] * dqdM + pen[:, None] * np.matmul(M, D).reshape(k, n * n)
    grad *= settings.mask_flat
    if settings.meta:
        hm_flat = B[:, sl["hm"]]
        loga_flat -= settings.meta_rate * grad * hm_flat
        np.clip(loga_flat, *LOG_ALPHA_BOUNDS, out=loga_flat)
    step = np.exp(loga_flat) * grad
    too_big = np.abs(step).max(axis=1) > STEP_GUARD * np.abs(M_flat).max(axis=1)
    if too_big.any():
        loga_flat[too_big] -= math.log(2.0)
        step[too_big] = 0.0
    M_flat -= step
    D[...] = np.matmul(M.transpose(0, 2, 1), M)
    if settings.meta:
        # IDBD (Sutton 1992) on log α: the trace hm ≈ ∂M/∂log α decays by the diagonal
        # curvature ∂²J/∂w² (∂w/∂M)² + ∂J/∂w ∂²w/∂M² + penalty term, with
        # ∂²J/∂w² ≈ 2E/W³ − 2e²/W² (the H and R terms' own w-dependence dropped).
        d2Jdw2 = (2.0 * E_sum / WJ**3 - 2.0 * e2 / WJ**2) * learn
        dwdM = dwdq[:, None] * dqdM
        d2wdM2 = d2wdq2[:, None] * dqdM**2 + dwdq[:, None] * 2.0 * np.tile(d * d, n)
        M2 = M * M
        pen2 = np.diagonal(D, axis1=1, axis2=2)[:, None, :] + M2.sum(axis=2)[:, :, None] + M2
        curv = d2Jdw2[:, None] * dwdM**2 + dJdw[:, None] * d2wdM2 + pen[:, None] * pen2.reshape(k, n * n)
        curv *= settings.mask_flat
        hm_flat *= np.maximum(1.0 - np.exp(loga_flat) * curv, 0.0)
        hm_flat -= step


# Derivation of ∂J/∂w (Schaal & Atkeson 1998's incremental approximation, redone here).
# With forgotten weights a_i = λ^(n−i) w_i, J1 = (1/W) Σ a_i ‖r_i‖²/(1 − h_i)², r_i the
# residual of the current fit. Differentiating in the newest sample's weight w, with
# ∂β/∂w = P z r_newᵀ and ∂P/∂w = −P z zᵀ P:
#   own term: r_new/(1 − h_new) = e_cv does not depend on w, so it contributes ‖e_cv‖²;
#   other samples: −2 (Pz)ᵀ [Σ a_i/(1−h_i)² z_i r_iᵀ] r_new
#                  − 2 (Pz)ᵀ [Σ a_i w_i ‖r_i‖²/(1−h_i)³ z_i z_iᵀ] (Pz);
#   normaliser: −E/W².
# Freezing each r_i = e_cv,i (1 − h_i) at the time it was learned gives the statistics
# H = Σ a_i/(1 − h_i) z_i e_cv,iᵀ and R = Σ a_i w_i ‖e_cv,i‖²/(1 − h_i) z_i z_iᵀ of the
# references, and ∂J1/∂w = (‖e_cv‖² − 2 (Pz)ᵀ H r − 2 (Pz)ᵀ R (Pz) − E/W)/W, with H, R
# over the *other* samples (hence before adding the current one) and E, W including it.
