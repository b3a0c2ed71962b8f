"""Dynamic linear policies by subspace identification (000 §2; Van Overschee & De Moor 1996).

The policy is the dual of a dynamical system: the environment's observations are its
*inputs* ``o`` and the actions its *outputs* ``a``, in innovation form

    z_{t+1} = A z_t + B o_t + K e_t,        a_t = C z_t + D o_t + e_t,

with ``e_t`` the part of the action the history cannot predict (covariance ``Re``). As a
policy it runs the steady-state Kalman predictor: ``act(o_t)`` returns ``C z_t + D o_t``,
``observe(a_t)`` forms ``e_t = a_t - C z_t - D o_t`` from the executed action and steps
``z_{t+1} = A z_t + B o_t + K e_t``.

Two identification methods:

``method="n4sid"`` — combined deterministic-stochastic N4SID (Van Overschee & De Moor 1996,
ch. 4): block Hankel matrices of past/future inputs and outputs (``horizon`` block rows
each), one LQ decomposition, the oblique projections ``O_i = Y_f /_{U_f} W_p`` and
``O_{i-1} = Y_f^- /_{U_f^-} W_p^+``, an SVD of the weighted ``W1 O_i W2`` ("n4sid": no weights;
"moesp": ``W2 = Pi_{U_f perp}``; "cva": also ``W1 = (Y_f Pi_{U_f perp} Y_f^T)^{-1/2}``), the
Kalman-filter state sequences ``X_i = Gamma_i^+ O_i`` and ``X_{i+1} = Gamma_{i-1}^+ O_{i-1}``,
``[A B; C D]`` by least squares, the residual covariances ``Q, S, R`` and the steady-state
Kalman gain from the Riccati equation. It assumes open-loop data: inputs uncorrelated with
the action noise.

``method="pbsid"`` — predictor-based subspace identification (PBSID-opt; Chiuso 2007,
van der Veen et al. 2013), consistent under closed loop, which is the LfD case: the
environment's observations respond to past actions. The predictor form
``z_{t+1} = (A - K C) z_t + (B - K D) o_t + K a_t`` makes the state a (nearly finite)
linear function of the past ``p = horizon`` pairs ``w = (o, a)``, so a VARX regression
``a_t = sum_k Xi_k w_{t-k} + D o_t + e_t`` is an unbiased least-squares problem even in
closed loop (``e_t`` is uncorrelated with everything before it and with ``o_t``). Its
coefficients ``Xi_k = C Abar^{k-1} [Bbar K]`` fill the product of the extended observability
and controllability matrices; an SVD of that product (innovation-whitened, data-weighted)
gives the state sequence; ``C, D`` follow by least squares and their residuals are the
innovations; then ``A, B, K`` by least squares on ``z_{t+1} = A z_t + B o_t + K e_t``. The
gain ``K`` is estimated directly (it *is* the steady-state predictor gain); no Riccati step.

The order is given, or chosen from the singular values (``order="auto"``): Bauer's (2001)
singular-value criterion ``SVC(n) = s_{n+1}^2 + n (do + 2 da) log(N) / N`` on canonical
correlations (N4SID: between the future actions and the past, both with the future
observations projected out; PBSID: between the past and the innovation-corrected future
``y_{t+j} - D u_{t+j} - sum_{k<=j} Xi_k w_{t+j-k}``, which is the state's contribution plus
white innovations), or by time-blocked cross-validation (``order="cv"``).

Data are centred and scaled per channel before identification; the fitted matrices ``A_``
to ``K_`` are in the data's units (centred coordinates), so Markov parameters and transfer
functions compare directly with a true controller's.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
import scipy.linalg

from lab.learners.policies import (
    AUTO,
    PolicyLearner,
    Segment,
    Standardizer,
    check_choice,
    check_positive,
)

__all__ = ["N4SIDPolicy", "StateSpaceModel", "IdentificationWarning", "n4sid", "pbsid", "svc_order"]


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


def _kalman_gain(A, C, Q, R, S) -> tuple[np.ndarray, np.ndarray]:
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
    K, Re = _kalman_gain(A, C, Q, R, S)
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


# ---------------------------------------------------------------------------- the policy


class N4SIDPolicy(PolicyLearner):
    """A linear dynamic policy identified by subspace methods; runs as a Kalman predictor.

    Args:
        order: state dimension, "auto" (singular-value criterion) or "cv" (time-blocked
            cross-validation over ``1..max_order``).
        horizon: block rows of the Hankel matrices (N4SID: past = future = horizon; PBSID:
            the VARX past window and the future window), or "auto" (cross-validation).
        method: "pbsid" (closed-loop consistent, the default for demonstrations) or "n4sid".
        weighting: N4SID's SVD weighting, "cva", "moesp" or "n4sid" (PBSID ignores it).
        feedthrough: estimate ``D`` (the action reacts to the current observation).
        max_order: the largest order "auto" and "cv" consider.
    """

    auto_grids: ClassVar[dict[str, tuple[Any, ...]]] = {"horizon": (5, 10, 15, 20)}

    def __init__(self, order: int | str = AUTO, *, horizon: int | str = 10, method: str = "pbsid",
                 weighting: str = "cva", feedthrough: bool = True, max_order: int = 10) -> None:
        self.order = order
        self.horizon = horizon
        self.method = method
        self.weighting = weighting
        self.feedthrough = feedthrough
        self.max_order = max_order

    def _check_params(self) -> None:
        if not (isinstance(self.order, str) and self.order in (AUTO, "cv")):
            check_positive(self.order, "order", integer=True)
        check_positive(self.horizon, "horizon", integer=True, allow_auto=True)
        check_choice(self.method, "method", ("pbsid", "n4sid"))
        check_choice(self.weighting, "weighting", ("cva", "moesp", "n4sid"))
        if not isinstance(self.feedthrough, bool):
            raise ValueError(f"feedthrough must be a bool, got {self.feedthrough!r}")
        check_positive(self.max_order, "max_order", integer=True)

    def _cv_grids(self) -> dict[str, tuple[Any, ...]]:
        grids = super()._cv_grids()
        if self.order == "cv":
            grids["order"] = tuple(range(1, int(self.max_order) + 1))
        return grids

    def _min_length_for(self, params: dict[str, Any]) -> int:
        h = int(params["horizon"])
        return 2 * h + 1 if params["method"] == "n4sid" else h + 2

    def _memory_for(self, params: dict[str, Any]) -> int:
        return int(params["horizon"]) * (2 if params["method"] == "n4sid" else 1)

    def _length_reason(self, params: dict[str, Any]) -> str:
        return f"method={params['method']!r}, horizon={params['horizon']}"

    def _fit(self, sequences: list[Segment], params: dict[str, Any]) -> None:
        obs = np.concatenate([s.observations for s in sequences])
        act = np.concatenate([s.actions for s in sequences])
        self.observation_scaler_, self.action_scaler_ = Standardizer(obs), Standardizer(act)
        us = [self.observation_scaler_(s.observations) for s in sequences]
        ys = [self.action_scaler_(s.actions) for s in sequences]
        labelled = any(s.targets is not s.actions and not np.array_equal(s.targets, s.actions) for s in sequences)
        order = params["order"]
        if params["method"] == "n4sid":
            if labelled:
                raise ValueError(
                    "targets that differ from the executed actions need method='pbsid' (N4SID's "
                    "Hankel matrices use one output sequence for past and future)"
                )
            model = n4sid(us, ys, int(params["horizon"]), order, weighting=params["weighting"],
                          feedthrough=params["feedthrough"], max_order=int(params["max_order"]))
        else:
            # Targets keep their own mean (they may be offset from the executed actions).
            target_mean = np.concatenate([s.targets for s in sequences]).mean(axis=0)
            targets = [(s.targets - target_mean) / self.action_scaler_.scale for s in sequences] if labelled else None
            model = pbsid(us, ys, int(params["horizon"]), order, feedthrough=params["feedthrough"],
                          max_order=int(params["max_order"]), targets=targets)
        # Back to data units: o = so * u + mo, a = sa * y + ma.
        so, sa = self.observation_scaler_.scale, self.action_scaler_.scale
        self.A_ = model.A
        self.B_ = model.B / so[None, :]
        self.C_ = sa[:, None] * model.C
        self.D_ = sa[:, None] * model.D / so[None, :]
        self.K_ = model.K / sa[None, :]
        self.Re_ = sa[:, None] * model.Re * sa[None, :]
        self.observation_mean_ = self.observation_scaler_.mean
        self.action_mean_ = self.action_scaler_.mean
        self.target_mean_ = target_mean if params["method"] == "pbsid" and labelled else self.action_mean_
        self.order_ = model.order
        self.singular_values_ = model.singular_values
        self.correlations_ = model.correlations
        self.eigenvalues_ = np.linalg.eigvals(self.A_)
        self.predictor_A_ = self.A_ - self.K_ @ self.C_
        radius = float(np.max(np.abs(np.linalg.eigvals(self.predictor_A_))))
        self.predictor_radius_ = radius
        if radius >= 1.0:
            warnings.warn(
                f"identified predictor A - K C has spectral radius {radius:.3f} >= 1; the policy's "
                "filter will diverge (try another order or horizon)", IdentificationWarning, stacklevel=4,
            )

    # ------------------------------------------------------------------ analysis
    def markov_parameters(self, count: int = 20) -> np.ndarray:
        """Impulse response from observations to actions, ``(count, da, do)``: ``D, CB, CAB, ...``."""
        self._require_fitted()
        return markov_parameters(self.A_, self.B_, self.C_, self.D_, count)

    def transfer_function(self, z: complex | np.ndarray) -> np.ndarray:
        """``D + C (z I - A)^{-1} B`` at each complex ``z``: ``(len(z), da, do)``."""
        self._require_fitted()
        zs = np.atleast_1d(np.asarray(z, dtype=complex))
        n = self.A_.shape[0]
        return np.stack([self.D_ + self.C_ @ np.linalg.solve(zk * np.eye(n) - self.A_, self.B_) for zk in zs])

    def to_statespace(self, dt: float | bool = True):
        """The deterministic part ``(A, B, C, D)`` as a ``control.StateSpace`` (centred units)."""
        import control

        self._require_fitted()
        return control.ss(self.A_, self.B_, self.C_, self.D_, dt)

    # ------------------------------------------------------------------ filtering
    def _reset(self) -> None:
        self.state_ = np.zeros(self.A_.shape[0])
        self._pending: np.ndarray | None = None
        self._pending_prediction: np.ndarray | None = None

    def _act(self, observation: np.ndarray) -> np.ndarray:
        o = observation - self.observation_mean_
        prediction = self.C_ @ self.state_ + self.D_ @ o
        self._pending, self._pending_prediction = o, prediction
        return prediction + self.target_mean_

    def _observe(self, action: np.ndarray) -> None:
        if self._pending is None:
            raise ValueError("observe(action) was called without a preceding act(observation)")
        innovation = (action - self.action_mean_) - self._pending_prediction
        self.state_ = self.A_ @ self.state_ + self.B_ @ self._pending + self.K_ @ innovation
        self._pending = self._pending_prediction = None

    def _predict_sequence(self, seq: Segment) -> np.ndarray:
        # The predictor as one linear recursion: z' = (A - K C) z + (B - K D) o + K a.
        self._reset()
        O = seq.observations - self.observation_mean_
        Acts = seq.actions - self.action_mean_
        Ab = self.predictor_A_
        drive = O @ (self.B_ - self.K_ @ self.D_).T + Acts @ self.K_.T
        z = self.state_
        out = np.empty_like(Acts)
        C, D = self.C_, self.D_
        for k in range(seq.T):
            out[k] = C @ z + D @ O[k]
            z = Ab @ z + drive[k]
        self.state_ = z
        return out + self.target_mean_
