"""Subspace identification of an innovation-form linear system from input/output sequences
(Van Overschee & De Moor 1996): pure functions on centred arrays, no policy and no state. The
policy that runs the identified system, :class:`~lab.learners.policy_id.n4sid.N4SIDPolicy`,
lives in ``n4sid.py``; its docstring says how observations and actions map to the inputs ``u``
and outputs ``y`` here. The model is

    z_{t+1} = A z_t + B u_t + K e_t,        y_t = C z_t + D u_t + e_t.

Two identification methods:

:func:`n4sid` — combined deterministic-stochastic N4SID (Van Overschee & De Moor 1996,
ch. 4): block Hankel matrices of past/future inputs and outputs (``horizon`` block rows
each), one LQ decomposition, the oblique projections ``O_i = Y_f /_{U_f} W_p`` and
``O_{i-1} = Y_f^- /_{U_f^-} W_p^+``, an SVD of the weighted ``W1 O_i W2`` ("n4sid": no weights;
"moesp": ``W2 = Pi_{U_f perp}``; "cva": also ``W1 = (Y_f Pi_{U_f perp} Y_f^T)^{-1/2}``), the
Kalman-filter state sequences ``X_i = Gamma_i^+ O_i`` and ``X_{i+1} = Gamma_{i-1}^+ O_{i-1}``,
``[A B; C D]`` by least squares, the residual covariances ``Q, S, R`` and the steady-state
Kalman gain from the Riccati equation. It assumes open-loop data: inputs uncorrelated with
the output noise.

:func:`pbsid` — predictor-based subspace identification (PBSID-opt; Chiuso 2007,
van der Veen et al. 2013), consistent under closed loop, which is the LfD case: the
environment's observations respond to past actions. The predictor form
``z_{t+1} = (A - K C) z_t + (B - K D) u_t + K y_t`` makes the state a (nearly finite)
linear function of the past ``p = horizon`` pairs ``w = (u, y)``, so a VARX regression
``y_t = sum_k Xi_k w_{t-k} + D u_t + e_t`` is an unbiased least-squares problem even in
closed loop (``e_t`` is uncorrelated with everything before it and with ``u_t``). Its
coefficients ``Xi_k = C Abar^{k-1} [Bbar K]`` fill the product of the extended observability
and controllability matrices; an SVD of that product (innovation-whitened, data-weighted)
gives the state sequence; ``C, D`` follow by least squares and their residuals are the
innovations; then ``A, B, K`` by least squares on ``z_{t+1} = A z_t + B u_t + K e_t``. The
gain ``K`` is estimated directly (it *is* the steady-state predictor gain); no Riccati step.

The order is given, or chosen from the singular values (``order="auto"``): Bauer's (2001)
singular-value criterion ``SVC(n) = s_{n+1}^2 + n (du + 2 dy) log(N) / N`` on canonical
correlations (N4SID: between the future outputs and the past, both with the future
inputs projected out; PBSID: between the past and the innovation-corrected future
``y_{t+j} - D u_{t+j} - sum_{k<=j} Xi_k w_{t+j-k}``, which is the state's contribution plus
white innovations): :func:`svc_order`.

Either estimate can be refined by the prediction-error method (:func:`refine_prediction_error`;
Ljung 1999, ch. 7): from the subspace estimate, a trust-region least-squares search on
``(A, B, C, D, K)`` minimises the summed squared one-step prediction errors of the training
sequences. Subspace estimates are consistent but not efficient; the prediction-error minimum is the Gaussian
maximum-likelihood estimate, consistent in closed loop too, and the subspace estimate is the
starting point it needs (the criterion has local minima).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.optimize
from numba import njit

from lab.learners.policy_id.policies import AUTO

__all__ = ["StateSpaceModel", "IdentificationWarning", "kalman_predictor_gain", "markov_parameters", "n4sid", "pbsid",
           "prediction_errors",
           "refine_prediction_error", "svc_order"]


class IdentificationWarning(UserWarning):
    """An identified model is questionable (e.g. its predictor is unstable)."""


@dataclass(frozen=True)
class StateSpaceModel:
    """An innovation-form model ``z' = A z + B u + K e``, ``y = C z + D u + e``."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    K: np.ndarray
    Re: np.ndarray  # innovation covariance
    singular_values: np.ndarray  # the (weighted) singular values the order was read from
    correlations: np.ndarray  # canonical-correlation-like values used by the order criterion
    order: int

    def markov_parameters(self, count: int) -> np.ndarray:
        """``(count, dy, du)``: ``D, C B, C A B, ...``."""
        return markov_parameters(self.A, self.B, self.C, self.D, count)


def markov_parameters(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, count: int) -> np.ndarray:
    """Impulse response ``h_0 = D, h_k = C A^{k-1} B`` of ``(A, B, C, D)``, shape ``(count, dy, du)``."""
    out = np.empty((count, C.shape[0], B.shape[1]))
    if count:
        out[0] = D
    power_B = B
    for k in range(1, count):
        out[k] = C @ power_B
        power_B = A @ power_B
    return out


# ---------------------------------------------------------------------------- order choice


def svc_order(correlations: np.ndarray, n_samples: int, params_per_order: int, max_order: int) -> int:
    """Bauer's singular-value criterion: ``argmin_n s_{n+1}^2 + n * params * log(N) / N``.

    ``correlations`` are canonical-correlation-like values in [0, 1], largest first.
    """
    s2 = np.concatenate([np.asarray(correlations, dtype=float) ** 2, [0.0]])
    top = int(min(max_order, len(correlations)))
    penalty = params_per_order * np.log(max(n_samples, 2)) / max(n_samples, 1)
    crit = [s2[n] + n * penalty for n in range(top + 1)]
    return max(int(np.argmin(crit)), 1)


# ---------------------------------------------------------------------------- helpers


def _lstsq_right(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """``X`` minimising ``|A - X B|_F`` (minimum norm)."""
    if B.shape[0] == 0:
        return np.zeros((A.shape[0], 0))
    return np.linalg.lstsq(B.T, A.T, rcond=None)[0].T


def _project(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Row-space projection ``A / B`` of coefficient matrices (rows of ``L`` in ``H = L Q^T``)."""
    if B.shape[0] == 0:
        return np.zeros_like(A)
    return _lstsq_right(A, B) @ B


def _perp(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """``A Pi_{B perp}``: what of ``A`` is orthogonal to the rows of ``B``."""
    return A - _project(A, B)


def _oblique(A: np.ndarray, B: np.ndarray, C: np.ndarray) -> np.ndarray:
    """Oblique projection ``A /_B C = [A Pi_{B perp}] [C Pi_{B perp}]^+ C``."""
    return _lstsq_right(_perp(A, B), _perp(C, B)) @ C


def _inv_sqrt_psd(M: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``M^{-1/2}`` and ``M^{1/2}`` of a symmetric PSD matrix (tiny eigenvalues floored)."""
    w, V = np.linalg.eigh((M + M.T) / 2)
    w = np.maximum(w, 1e-12 * max(float(w.max(initial=0.0)), 1e-300))
    return (V / np.sqrt(w)) @ V.T, (V * np.sqrt(w)) @ V.T


def _hankel(x: np.ndarray, rows: int, cols: int) -> np.ndarray:
    """Block Hankel matrix: column ``j`` stacks ``x_j, x_{j+1}, ..., x_{j+rows-1}``."""
    windows = np.lib.stride_tricks.sliding_window_view(x, (rows, x.shape[1]))[:cols, 0]  # (cols, rows, d)
    return windows.reshape(cols, rows * x.shape[1]).T


def kalman_predictor_gain(A, C, Q, R, S) -> tuple[np.ndarray, np.ndarray]:
    """Steady-state predictor gain ``K = (A P C^T + S)(C P C^T + R)^{-1}`` from the DARE
    ``P = A P A^T + Q - (A P C^T + S)(C P C^T + R)^{-1}(A P C^T + S)^T``, and the innovation
    covariance ``C P C^T + R``."""
    n = A.shape[0]
    Q = (Q + Q.T) / 2 + 1e-10 * np.trace(Q) / max(n, 1) * np.eye(n)
    R = (R + R.T) / 2
    try:
        P = scipy.linalg.solve_discrete_are(A.T, C.T, Q, R, s=S)
        if not np.all(np.isfinite(P)):
            raise np.linalg.LinAlgError("non-finite Riccati solution")
        Re = C @ P @ C.T + R
        return np.linalg.solve(Re.T, (A @ P @ C.T + S).T).T, (Re + Re.T) / 2
    except (np.linalg.LinAlgError, ValueError):
        # The residuals of the state equation are K e already when the states are Kalman
        # states: S = K R, the gain without the Riccati step.
        warnings.warn("Riccati equation unsolvable; using K = S R^-1", IdentificationWarning, stacklevel=3)
        return np.linalg.lstsq(R.T, S.T, rcond=None)[0].T, R


# ---------------------------------------------------------------------------- N4SID


def n4sid(us: list[np.ndarray], ys: list[np.ndarray], horizon: int, order: int | str = AUTO, *,
          weighting: str = "cva", feedthrough: bool = True, max_order: int = 10) -> StateSpaceModel:
    """Combined deterministic-stochastic N4SID on (already centred) input/output sequences.

    ``us[k]`` is ``(T_k, m)``, ``ys[k]`` is ``(T_k, l)``; each needs ``T_k >= 2 horizon + 1``.
    Returns the innovation-form model; ``order`` is an int or "auto" (SVC).
    """
    i = int(horizon)
    if i < 2:
        raise ValueError(f"N4SID needs horizon >= 2 (the shifted observability matrix), got {i}")
    m, l = us[0].shape[1], ys[0].shape[1]
    blocks = []
    for u, y in zip(us, ys):
        j = u.shape[0] - 2 * i + 1
        blocks.append(np.vstack([_hankel(u, 2 * i, j), _hankel(y, 2 * i, j)]))
    H = np.hstack(blocks)
    J = H.shape[1]
    if J < H.shape[0]:
        raise ValueError(
            f"N4SID with horizon={i} needs at least {H.shape[0]} Hankel columns "
            f"(2*horizon*(do+da)); the data give {J}: use more data or a shorter horizon"
        )
    H /= np.sqrt(J)
    # LQ decomposition H = L Q^T: every projection below works on rows of L (Q^T Q = I).
    L = np.linalg.qr(H.T, mode="r").T

    def U(a, b):
        return L[a * m: b * m]

    def Y(a, b):
        return L[2 * i * m + a * l: 2 * i * m + b * l]

    Uf, Yf = U(i, 2 * i), Y(i, 2 * i)
    Wp = np.vstack([U(0, i), Y(0, i)])
    Wp_plus = np.vstack([U(0, i + 1), Y(0, i + 1)])
    Uf_minus, Yf_minus = U(i + 1, 2 * i), Y(i + 1, 2 * i)
    Ui, Yi = U(i, i + 1), Y(i, i + 1)

    Oi = _oblique(Yf, Uf, Wp)
    Oi_minus = _oblique(Yf_minus, Uf_minus, Wp_plus)
    Oi_perp = _perp(Oi, Uf)
    Yf_perp = _perp(Yf, Uf)
    W1_cva, W1_cva_inv = _inv_sqrt_psd(Yf_perp @ Yf_perp.T)
    # Canonical correlations between future outputs and the past given the future inputs:
    # the scale-free numbers the order criterion reads, whatever the weighting.
    correlations = np.clip(np.linalg.svd(W1_cva @ Oi_perp, compute_uv=False), 0.0, 1.0)
    if weighting == "cva":
        M, W1_inv = W1_cva @ Oi_perp, W1_cva_inv
    elif weighting == "moesp":
        M, W1_inv = Oi_perp, np.eye(Oi.shape[0])
    else:
        M, W1_inv = Oi, np.eye(Oi.shape[0])
    Us, s, _ = np.linalg.svd(M, full_matrices=False)
    n = svc_order(correlations, J, m + 2 * l, max_order) if order == AUTO else int(order)
    n = max(1, min(n, (i - 1) * l, int(np.sum(s > 1e-12 * s[0])) if s[0] > 0 else 1))
    Gamma = W1_inv @ (Us[:, :n] * np.sqrt(s[:n]))
    Xi = np.linalg.pinv(Gamma) @ Oi
    Xi_plus = np.linalg.pinv(Gamma[:-l]) @ Oi_minus

    regress = np.vstack([Xi, Ui])
    AB = _lstsq_right(Xi_plus, regress)
    CD = _lstsq_right(Yi, regress) if feedthrough else np.hstack([_lstsq_right(Yi, Xi), np.zeros((l, m))])
    A, B, C, D = AB[:, :n], AB[:, n:], CD[:, :n], CD[:, n:]
    rho_w = Xi_plus - AB @ regress
    rho_v = Yi - CD @ regress
    Q, S, R = rho_w @ rho_w.T, rho_w @ rho_v.T, rho_v @ rho_v.T
    K, Re = kalman_predictor_gain(A, C, Q, R, S)
    return StateSpaceModel(A, B, C, D, K, Re, s, correlations, n)


# ---------------------------------------------------------------------------- PBSID


def pbsid(us: list[np.ndarray], ys: list[np.ndarray], past: int, order: int | str = AUTO, *,
          feedthrough: bool = True, max_order: int = 10, future: int | None = None,
          targets: list[np.ndarray] | None = None) -> StateSpaceModel:
    """Predictor-based subspace identification (closed-loop consistent) on centred data.

    ``us[k]`` is ``(T_k, m)``, ``ys[k]`` ``(T_k, l)``; each needs ``T_k >= past + 2``.
    ``targets`` (default ``ys``) are the outputs to predict when they differ from the
    fed-back outputs ``ys`` (DAgger: expert labels vs executed actions): the regressions then
    predict the targets from the past of ``(us, ys)``, and the innovation that drives the
    state is formed with ``ys``, as the filter will form it.
    """
    p = int(past)
    f = p if future is None else int(future)
    m, l = us[0].shape[1], ys[0].shape[1]
    r = m + l
    targets = ys if targets is None else targets
    Zs, Us, Ys, Es = [], [], [], []
    for u, y, y_target in zip(us, ys, targets):
        w = np.hstack([u, y])
        T = w.shape[0]
        # Row t - p: the p pairs before t, oldest first.
        Zs.append(np.lib.stride_tricks.sliding_window_view(w, (p, r))[: T - p, 0].reshape(T - p, p * r))
        Us.append(u[p:])
        Ys.append(y_target[p:])
        Es.append(y[p:])
    Z, Uc, Yc, Yfed = np.vstack(Zs), np.vstack(Us), np.vstack(Ys), np.vstack(Es)
    N = Z.shape[0]
    if N < p * r + m + 1:
        raise ValueError(
            f"PBSID with horizon={p} needs at least {p * r + m + 1} samples after the first "
            f"{p} of each trajectory; the data give {N}: use more data or a shorter horizon"
        )
    Phi = np.hstack([Z, Uc]) if feedthrough else Z
    theta = np.linalg.lstsq(Phi, Yc, rcond=None)[0]
    E = Yc - Phi @ theta
    Xi = theta[: p * r].T  # (l, p r); column block c is lag p - c
    Re_varx = E.T @ E / N

    def lag(k):  # Xi_k = C Abar^{k-1} [Bbar K], k = 1..p
        c = p - k
        return Xi[:, c * r: (c + 1) * r]

    GK = np.zeros((f * l, p * r))
    for j in range(f):
        for c in range(p):
            q = (p - c) + j
            if q <= p:
                GK[j * l: (j + 1) * l, c * r: (c + 1) * r] = lag(q)
    W1 = np.kron(np.eye(f), _inv_sqrt_psd(Re_varx)[0])
    _, Gz_half = _inv_sqrt_psd(Z.T @ Z / N)
    Usv, s, _ = np.linalg.svd(W1 @ GK @ Gz_half, full_matrices=False)
    correlations = _future_past_correlations(us, ys, targets, Xi, theta[p * r:].T if feedthrough else np.zeros((l, m)),
                                             p, f)
    n = svc_order(correlations, N, m + 2 * l, max_order) if order == AUTO else int(order)
    n = max(1, min(n, f * l, int(np.sum(s > 1e-12 * s[0])) if s[0] > 0 else 1))
    # State z_t = S_n^{-1/2} U_n^T W1 (Gamma K) Z_t: a basis of the estimated state space.
    project = (Usv[:, :n] / np.sqrt(s[:n])).T @ W1 @ GK
    states = [Zk @ project.T for Zk in Zs]
    X = np.vstack(states)
    regress = np.hstack([X, Uc]) if feedthrough else X
    CD = np.linalg.lstsq(regress, Yc, rcond=None)[0].T
    if not feedthrough:
        CD = np.hstack([CD, np.zeros((l, m))])
    C, D = CD[:, :n], CD[:, n:]
    innovations = Yfed - X @ C.T - Uc @ D.T  # what the filter will see: fed-back minus predicted
    # A, B, K from consecutive states within each trajectory.
    rows, targets, start = [], [], 0
    for Xk in states:
        T = Xk.shape[0]
        e = innovations[start: start + T]
        u = Uc[start: start + T]
        rows.append(np.hstack([Xk[:-1], u[:-1], e[:-1]]))
        targets.append(Xk[1:])
        start += T
    ABK = np.linalg.lstsq(np.vstack(rows), np.vstack(targets), rcond=None)[0].T
    A, B, K = ABK[:, :n], ABK[:, n: n + m], ABK[:, n + m:]
    residual = Yc - X @ C.T - Uc @ D.T
    Re = residual.T @ residual / N
    return StateSpaceModel(A, B, C, D, K, (Re + Re.T) / 2, s, correlations, n)


def _future_past_correlations(us, ys, targets, Xi, D, p, f) -> np.ndarray:
    """Canonical correlations between the past ``Z_t`` and the innovation-corrected future.

    ``ytilde_{t+j} = y_{t+j} - D u_{t+j} - sum_{k=1..j} Xi_k w_{t+j-k}`` is ``C Abar^j z_t``
    plus the white innovation ``e_{t+j}`` (up to the VARX truncation), so its canonical
    correlations with the past behave like CVA's in open loop: the numbers SVC reads.
    """
    r = Xi.shape[1] // p
    Zs, Fs = [], []
    for u, y_fed, y in zip(us, ys, targets):
        w = np.hstack([u, y_fed])
        T = w.shape[0]
        count = T - p - f + 1
        if count < 1:
            continue
        Zs.append(np.lib.stride_tricks.sliding_window_view(w, (p, r))[:count, 0].reshape(count, p * r))
        blocks = []
        for j in range(f):
            t = slice(p + j, p + j + count)
            block = y[t] - u[t] @ D.T
            for k in range(1, j + 1):
                c = p - k
                block = block - w[p + j - k: p + j - k + count] @ Xi[:, c * r: (c + 1) * r].T
            blocks.append(block)
        Fs.append(np.hstack(blocks))
    if not Zs:
        return np.zeros(0)
    Z, F = np.vstack(Zs), np.vstack(Fs)
    Z, F = Z - Z.mean(0), F - F.mean(0)
    wz, wf = _inv_sqrt_psd(Z.T @ Z)[0], _inv_sqrt_psd(F.T @ F)[0]
    return np.clip(np.linalg.svd(wf @ (F.T @ Z) @ wz, compute_uv=False), 0.0, 1.0)


# ---------------------------------------------------------------------------- prediction error


@njit(cache=True)
def _predictor_errors(Abar, drive, C, D, u, y, out):
    """The predictor recursion of :func:`prediction_errors` on one sequence, into ``out``."""
    n, m, l = Abar.shape[0], u.shape[1], y.shape[1]
    z = np.zeros(n)
    z_next = np.empty(n)
    for t in range(u.shape[0]):
        for j in range(l):
            e = y[t, j]
            for i in range(n):
                e -= C[j, i] * z[i]
            for i in range(m):
                e -= D[j, i] * u[t, i]
            out[t, j] = e
        for i in range(n):
            acc = 0.0
            for k in range(n):
                acc += Abar[i, k] * z[k]
            for k in range(m):
                acc += drive[i, k] * u[t, k]
            for k in range(l):
                acc += drive[i, m + k] * y[t, k]
            z_next[i] = acc
        for i in range(n):
            z[i] = z_next[i]


def prediction_errors(A, B, C, D, K, us: list[np.ndarray], ys: list[np.ndarray], skip: int = 0) -> np.ndarray:
    """One-step prediction errors ``e_t = y_t - C z_t - D u_t`` of the innovation-form
    predictor ``z' = (A - K C) z + (B - K D) u + K y`` from ``z = 0`` on each sequence, stacked
    ``(sum T_k, dy)``, each sequence's first ``skip`` left out. The recursion itself, compiled
    (a transfer-function form, ``ss2tf`` + ``lfilter``, is faster but loses all accuracy at
    orders ~8-10 with poles near 1, which a 60 Hz policy has)."""
    Abar = np.ascontiguousarray(A - K @ C, dtype=np.float64)
    drive = np.ascontiguousarray(np.hstack([B - K @ D, K]), dtype=np.float64)
    C, D = np.ascontiguousarray(C, dtype=np.float64), np.ascontiguousarray(D, dtype=np.float64)
    errors = []
    for u, y in zip(us, ys):
        out = np.empty((u.shape[0], C.shape[0]))
        _predictor_errors(Abar, drive, C, D, np.ascontiguousarray(u, dtype=np.float64),
                          np.ascontiguousarray(y, dtype=np.float64), out)
        errors.append(out[skip:])
    return np.concatenate(errors)


# Relative tolerance of the refinement (on the criterion and the parameters): least_squares'
# default 1e-8 stops where two fits of the same data, one shifted by constant offsets, still
# predict ~4e-5 apart (in standardised units); 1e-10 brings that to ~2e-6 for ~25 % more time.
_PEM_TOLERANCE = 1e-10


def refine_prediction_error(model: StateSpaceModel, us: list[np.ndarray], ys: list[np.ndarray], *,
                            feedthrough: bool = True, max_iterations: int = 30, skip: int = 0) -> StateSpaceModel:
    """``model`` refined by the prediction-error method (see the module docstring): the
    ``(A, B, C, D, K)`` (``D`` fixed at 0 without ``feedthrough``) that minimise the sum of
    squared :func:`prediction_errors` on the (centred) sequences, by scipy's trust-region
    reflective least squares (``least_squares(method="trf")``, finite-difference Jacobian, at
    most ``max_iterations`` iterations, so at most as many Jacobians, relative tolerance 1e-10) from
    ``model``, the first ``skip`` errors of each sequence (the predictor's start-up from
    ``z = 0``) left out. The refined model is returned
    only if it predicts the training data better, its predictor ``A - K C`` is stable and
    ``A`` is stable where ``model``'s was; else ``model`` itself. The parametrisation is the
    full one (its n² similarity directions are flat; the trust region copes).
    ``Re`` becomes the covariance of the refined errors.

    Not ``method="lm"``: scipy's MINPACK path gave a different refined model from one call to
    the next on the same inputs in the same process (up to 1e-3 in ``A`` after a few heap
    allocations in between: the flat directions turn a last-bit difference into a drift), so
    the same seed did not give the same numbers (``tests/test_policy_learners.py``
    ``test_same_seed_same_model[pbsid]`` failed now and then). ``trf`` gives the same bits."""
    A, B, C, D, K = model.A, model.B, model.C, model.D, model.K
    n, m, l = A.shape[0], B.shape[1], C.shape[0]
    shapes = [(n, n), (n, m), (l, n), (l, m), (n, l)] if feedthrough else [(n, n), (n, m), (l, n), (n, l)]

    def unpack(theta):
        parts, start = [], 0
        for shape in shapes:
            size = shape[0] * shape[1]
            parts.append(theta[start : start + size].reshape(shape))
            start += size
        if not feedthrough:
            parts.insert(3, np.zeros((l, m)))
        return parts

    start = np.concatenate([M.ravel() for M in ((A, B, C, D, K) if feedthrough else (A, B, C, K))])

    def residuals(theta):
        return prediction_errors(*unpack(theta), us, ys, skip).ravel()

    before = residuals(start)
    if not np.all(np.isfinite(before)) or np.max(np.abs(np.linalg.eigvals(A - K @ C))) >= 1.0:
        return model  # an unstable predictor's errors grow without bound: no criterion to descend
    # trf's max_nfev counts the evaluations at trial points, one per iteration, and not the
    # Jacobian's finite differences: it caps the iterations. (It was once max_iterations * (size
    # + 1), meant as that many Jacobians' worth of evaluations, but allowing that many iterations:
    # a 156-parameter refinement on the arm-held pole ran its 4665 Jacobians, 3 min, unconverged.)
    with np.errstate(over="ignore", invalid="ignore"):
        fit = scipy.optimize.least_squares(residuals, start, method="trf", max_nfev=max_iterations,
                                           ftol=_PEM_TOLERANCE, xtol=_PEM_TOLERANCE, gtol=_PEM_TOLERANCE)
    if not (np.all(np.isfinite(fit.x)) and np.all(np.isfinite(fit.fun)) and fit.fun @ fit.fun < before @ before):
        return model
    A2, B2, C2, D2, K2 = unpack(fit.x)
    # The predictor must stay stable, and so must A itself where the start's was: a policy
    # acting on its own actions sees no innovation, and its filter then runs on A alone.
    radius = np.max(np.abs(np.linalg.eigvals(A2)))
    if np.max(np.abs(np.linalg.eigvals(A2 - K2 @ C2))) >= 1.0 or radius > max(np.max(np.abs(np.linalg.eigvals(A))), 1.0 - 1e-9):
        return model
    errors = fit.fun.reshape(-1, l)
    Re = errors.T @ errors / errors.shape[0]
    return StateSpaceModel(A2, B2, C2, D2, K2, (Re + Re.T) / 2, model.singular_values, model.correlations, model.order)
