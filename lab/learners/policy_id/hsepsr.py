"""A nonparametric dynamic policy: a predictive state representation learned by two-stage
regression with random Fourier features (HSE-PSR, Boots, Gretton & Gordon 2013, in the
two-stage-regression form of Hefny, Downey & Gordon 2015 and the RFF-PSR of Downey et al.
2017), with the roles of 000's duality: observations are the system's *inputs*, actions its
*outputs*.

Windows and features (fitted on the training data). Data are standardised per channel; in a
window each observation channel is weighted by ``1/sqrt(do)`` and each action channel by
``1/sqrt(da)``, so a step's observation and action weigh alike whatever their sizes.

- history ``h_t = (o, a)_{t-k..t-1}`` -> ``eta_t`` (``2 future_dim`` directions); future ``f_t = a_{t..t+k-1}`` (the
  policy's outputs only: the observations' own dynamics belong to the environment, not to
  the policy's state; ``future="joint"`` uses ``(o, a)``) -> ``psi_t``; current input ``o_t``
  -> ``phi_t``; current output ``a_t`` -> ``gamma_t``.
- Each block: ``n_rff`` random Fourier feature pairs of an RBF kernel (median-heuristic
  bandwidth times ``bandwidth_scale``), a streaming randomized-SVD projection onto the leading
  principal directions, and a constant feature first. ``gamma`` is whitened and also carries
  the standardised action itself, so the action's linear part is always represented.

Learning:

1. Stage 1 (ridge): the predicted future ``E[psi_t | h_t]`` from ``eta_t``. The state space
   is the principal subspace of these predictions (the SVD of the future-history
   cross-covariance, as in spectral learning and N4SID): directions with singular value
   above ``state_tol`` times the largest, at most ``state_dim``. The predictive state is
   ``qbar_t = [1, V^T (E[psi_t | h_t] - mean)]``.
2. Stage 2 (ridge): the extended state conditioned on the input by multiplication,
   ``E[xi_t | h_t, o_t] = W (qbar_t kron phi_t)``, with the extended future
   ``xi_t = [psi_{t+1} kron gamma_t, gamma_t kron gamma_t]`` (``psi_{t+1}`` in state
   coordinates). An instrumental-variable regression: the regressors are functions of
   ``(h_t, o_t)`` only, so the noise in ``xi_t`` does not bias ``W``.
3. Read-out (ridge): ``E[a_t | h_t, o_t] = R (q_t kron phi_t)``.
4. Refinement (``refine`` rounds, the data aggregation of predictive state inference
   machines, Sun et al. 2016): run the filter over the training trajectories, add its states
   to the stage-2 training set, refit ``W``; the read-out is refitted on the latest filtered
   states, the ones it will be applied to.

Filtering (the policy), with ``[C_{psi gamma}, C_{gamma gamma}] = W (q_t kron phi(o_t))``:
``reset`` sets ``q`` to the mean training state; ``act(o_t)`` returns ``R (q_t kron phi(o_t))``;
``observe(a_t)`` conditions on the executed action by the kernel Bayes rule,

    q_{t+1} = C_{psi gamma} (C + lam I)^{-1} gamma(a_t),   then   q_{t+1} /= q_{t+1}[0],

with ``C`` the stationary second moment of ``gamma`` (``kbr="stationary"``, the default: the
product then projects the likelihood ratio ``p(a | state) / p(a)`` onto the action features,
and the renormalisation makes it the Bayes update of the predictive state) or the predicted
conditional one ``C_{gamma gamma}`` (``kbr="conditional"``, the textbook rule; its solve
amplifies the estimation noise of the predicted moments and is fragile), ``lam = kbr_reg``
times the mean eigenvalue of ``C``. The new state is clipped to the range of the training
states widened by half of it, and falls back to the action-free prediction ``C_{psi gamma}
e_1`` when the renormaliser is not positive (2SR guarantees neither; our guards).
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from lab.learners.policy_id.policies import (
    BANDWIDTH_SCALE_RANGE,
    PolicyLearner,
    Segment,
    Standardizer,
    check_choice,
    check_positive,
    check_seed,
    generator,
    ridge_solve,
)
from lab.learners.policy_id.reactive import median_bandwidth

__all__ = ["HSEPSRPolicy", "RFFProjection"]

_CHUNK = 4096  # rows per pass over random features: bounded memory whatever the data size


class RFFProjection:
    """Random Fourier features of an RBF kernel, projected onto their leading principal
    directions by a streaming randomized SVD, with a constant feature first.

    ``fit`` makes three passes over the data in chunks (sketch, one power iteration, final
    small eigenproblem), so memory stays ``O(chunk * n_rff)`` and time ``O(N)``.
    """

    def __init__(self, n_rff: int, dim: int, bandwidth_scale: float, rng: np.random.Generator, *, whiten: bool = False):
        self.n_rff, self.dim, self.bandwidth_scale, self.rng = int(n_rff), int(dim), float(bandwidth_scale), rng
        self.whiten = whiten

    def _raw(self, X: np.ndarray) -> np.ndarray:
        Z = X @ self.W_
        return np.hstack([np.cos(Z), np.sin(Z)]) / np.sqrt(self.n_rff)

    def fit(self, X: np.ndarray) -> RFFProjection:
        rng = self.rng
        self.bandwidth_ = median_bandwidth(X, rng) * self.bandwidth_scale
        self.W_ = rng.standard_normal((X.shape[1], self.n_rff)) / self.bandwidth_
        N, D = X.shape[0], 2 * self.n_rff
        dim = min(self.dim, D, max(N - 1, 1))
        k = min(dim + 10, D)
        # Pass 1: sketch of the centred features' row space, Phi_c^T Omega.
        sketch, colsum, total = np.zeros((D, k)), np.zeros(k), np.zeros(D)
        for lo in range(0, N, _CHUNK):
            F = self._raw(X[lo: lo + _CHUNK])
            omega = rng.standard_normal((F.shape[0], k))
            sketch += F.T @ omega
            colsum += omega.sum(axis=0)
            total += F.sum(axis=0)
        mean = total / N
        basis = np.linalg.qr(sketch - np.outer(mean, colsum))[0]
        # Passes 2-3: one power iteration, then Phi_c^T Phi_c on the final basis.
        for pass_ in range(2):
            gram = np.zeros((D, basis.shape[1]))
            for lo in range(0, N, _CHUNK):
                F = self._raw(X[lo: lo + _CHUNK])
                gram += F.T @ (F @ basis)
            gram -= N * np.outer(mean, mean @ basis)  # centring: Phi_c^T Phi_c = Phi^T Phi - N m m^T
            if pass_ == 0:
                basis = np.linalg.qr(gram)[0]
        small = basis.T @ gram
        w, V = np.linalg.eigh((small + small.T) / 2)
        order = np.argsort(w)[::-1][:dim]
        variances = np.maximum(w[order], 0.0) / N
        keep = variances > 1e-10 * max(float(variances.max(initial=0.0)), 1e-300)
        self.mean_ = mean
        self.variances_ = variances[keep]  # of the projected coordinates, before any whitening
        self.components_ = (basis @ V[:, order])[:, keep]
        if self.whiten:  # unit variance per direction, so a solve's regulariser acts alike on all
            self.components_ = self.components_ / np.sqrt(self.variances_)
        return self

    def __call__(self, X: np.ndarray) -> np.ndarray:
        out = np.empty((X.shape[0], 1 + self.components_.shape[1]))
        out[:, 0] = 1.0
        for lo in range(0, X.shape[0], _CHUNK):
            out[lo: lo + _CHUNK, 1:] = (self._raw(X[lo: lo + _CHUNK]) - self.mean_) @ self.components_
        return out


def _windows(x: np.ndarray, length: int) -> np.ndarray:
    """Row ``s``: ``x[s], ..., x[s + length - 1]`` flattened."""
    T = x.shape[0] - length + 1
    return np.lib.stride_tricks.sliding_window_view(x, (length, x.shape[1]))[:T, 0].reshape(T, -1)


def _kron_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise Kronecker products: row ``t`` is ``kron(a[t], b[t])``."""
    return (a[:, :, None] * b[:, None, :]).reshape(a.shape[0], -1)


class HSEPSRPolicy(PolicyLearner):
    """Predictive-state dynamic policy by two-stage regression with random Fourier features.

    Args:
        window: length ``k`` of the history and future windows (time steps).
        n_rff: random Fourier feature pairs per block.
        state_dim: the largest state dimension (the state is that plus a constant).
        state_tol: keep state directions whose singular value is at least this fraction of
            the largest, or "auto" (time-blocked cross-validation).
        future_dim: projected features of the future window (the state is read from them).
        input_dim: projected features of the current observation.
        output_dim: projected features of the action (the standardised action is added).
        ridge: penalty of every regression, a fraction of the mean feature energy, or "auto".
        kbr: "stationary" or "conditional" second moment in the kernel Bayes rule.
        kbr_reg: its regulariser, a fraction of that moment's mean eigenvalue, or "auto".
        future: "actions" (the policy's outputs) or "joint" (observations and actions).
        bandwidth_scale: multiplies every median-heuristic bandwidth.
        refine: rounds of refitting on filtered training states (data aggregation).
        seed: seeds every random draw (features, sketches, bandwidth subsamples).
    """

    auto_grids: ClassVar[dict[str, tuple[Any, ...]]] = {
        "ridge": (1e-1, 1e-2, 1e-3),
        "kbr_reg": (1.0, 1e-1, 1e-2),
        "state_tol": (0.3, 0.1, 0.03),
    }

    def __init__(self, *, window: int = 5, n_rff: int = 500, state_dim: int = 10, state_tol: float | str = 0.1,
                 future_dim: int = 50, input_dim: int = 10, output_dim: int = 5, ridge: float | str = 1e-2,
                 kbr: str = "stationary", kbr_reg: float | str = 1e-1, future: str = "actions",
                 bandwidth_scale: float = 1.0, refine: int = 2, seed: int = 0) -> None:
        self.window = window
        self.n_rff = n_rff
        self.state_dim = state_dim
        self.state_tol = state_tol
        self.future_dim = future_dim
        self.input_dim = input_dim
        self.output_dim = output_dim
        self.ridge = ridge
        self.kbr = kbr
        self.kbr_reg = kbr_reg
        self.future = future
        self.bandwidth_scale = bandwidth_scale
        self.refine = refine
        self.seed = seed

    def _check_params(self) -> None:
        for name in ("window", "n_rff", "state_dim", "future_dim", "input_dim", "output_dim"):
            check_positive(getattr(self, name), name, integer=True)
        check_positive(self.state_tol, "state_tol", allow_zero=True, allow_auto=True)
        check_positive(self.ridge, "ridge", allow_auto=True)
        check_positive(self.kbr_reg, "kbr_reg", allow_auto=True)
        check_choice(self.kbr, "kbr", ("stationary", "conditional"))
        check_choice(self.future, "future", ("actions", "joint"))
        check_positive(self.bandwidth_scale, "bandwidth_scale", within=BANDWIDTH_SCALE_RANGE)
        check_positive(self.refine, "refine", integer=True, allow_zero=True)
        check_seed(self.seed)

    def min_length_for(self, params: dict[str, Any]) -> int:
        return 2 * int(params["window"]) + 2

    def memory_for(self, params: dict[str, Any]) -> int:
        return 2 * int(params["window"]) + 1

    def _length_reason(self, params: dict[str, Any]) -> str:
        return f"window={params['window']} (history and future windows)"

    # ------------------------------------------------------------------ features
    def _standardised(self, seq: Segment) -> tuple[np.ndarray, np.ndarray]:
        return self.observation_scaler_(seq.observations), self.action_scaler_(seq.actions)

    def _gamma(self, a_std: np.ndarray) -> np.ndarray:
        g = self.output_features_(a_std)
        return np.hstack([g[:, :1], a_std, g[:, 1:]])

    def _state(self, future: np.ndarray) -> np.ndarray:
        """Future features (constant dropped) -> state coordinates, constant first."""
        coords = (future - self.future_mean_) @ self.state_basis_
        return np.hstack([np.ones((coords.shape[0], 1)), coords])

    def _features(self, sequences: list[Segment], params: dict[str, Any]) -> dict[str, Any]:
        """The scalers, the four random-feature maps and the training rows' features; sets the
        scalers and maps on ``self`` (``_gamma`` and ``_standardised`` read them)."""
        k = int(params["window"])
        self.observation_scaler_ = Standardizer(np.concatenate([s.observations for s in sequences]))
        self.action_scaler_ = Standardizer(np.concatenate([s.actions for s in sequences]))
        # Training rows t = k .. T-k-1: a full history before t and a full future after t+1.
        # The history and the kernel-Bayes conditioning use the executed actions (what the
        # filter will see); the future and the read-out use the targets (what it predicts).
        hist, fut, fut_next, obs, act, target = [], [], [], [], [], []
        for seq in sequences:
            o, a = self._standardised(seq)
            y = self.action_scaler_(seq.targets)
            wo, wa = 1.0 / np.sqrt(o.shape[1]), 1.0 / np.sqrt(a.shape[1])
            windows = _windows(np.hstack([o * wo, a * wa]), k)  # windows[s] = steps s .. s+k-1
            future = _windows(y * wa, k) if params["future"] == "actions" else _windows(np.hstack([o * wo, y * wa]), k)
            rows = np.arange(k, seq.T - k)
            hist.append(windows[rows - k])
            fut.append(future[rows])
            fut_next.append(future[rows + 1])
            obs.append(o[rows])
            act.append(a[rows])
            target.append(y[rows])
        H, F, F1 = np.vstack(hist), np.vstack(fut), np.vstack(fut_next)
        O, A, Y = np.vstack(obs), np.vstack(act), np.vstack(target)
        scale = float(self.bandwidth_scale)
        # One random stream per block, so that no block's draws depend on another's size.
        self.history_features_ = RFFProjection(self.n_rff, 2 * self.future_dim, scale, generator(self.seed, 0)).fit(H)
        self.future_features_ = RFFProjection(self.n_rff, self.future_dim, scale, generator(self.seed, 1)).fit(F)
        self.input_features_ = RFFProjection(self.n_rff, self.input_dim, scale, generator(self.seed, 2)).fit(O)
        self.output_features_ = RFFProjection(self.n_rff, self.output_dim, scale, generator(self.seed, 3),
                                              whiten=True).fit(A)
        maps = (self.observation_scaler_, self.action_scaler_, self.history_features_, self.future_features_,
                self.input_features_, self.output_features_)
        return {"maps": maps, "eta": self.history_features_(H), "psi": self.future_features_(F)[:, 1:],
                "psi_next": self.future_features_(F1)[:, 1:], "phi": self.input_features_(O), "gamma": self._gamma(A),
                "Y": Y}

    # What the features depend on (not the penalties, the state's size or the refinement): the
    # candidates of one cross-validation fold that differ only in those share them.
    _FEATURE_PARAMS = ("window", "future", "bandwidth_scale", "n_rff", "future_dim", "input_dim", "output_dim", "seed")

    def _fit(self, sequences: list[Segment], params: dict[str, Any]) -> None:
        k = int(params["window"])
        ridge, kbr_reg = float(params["ridge"]), float(params["kbr_reg"])
        cache = self._fit_cache
        key = ("features", *(params[name] for name in self._FEATURE_PARAMS))
        if cache is not None and key in cache:
            features = cache[key]
        else:
            features = self._features(sequences, params)
            if cache is not None:
                cache[key] = features
        (self.observation_scaler_, self.action_scaler_, self.history_features_, self.future_features_,
         self.input_features_, self.output_features_) = features["maps"]
        eta, psi, psi_next, phi, gamma, Y = (features[name] for name in ("eta", "psi", "psi_next", "phi", "gamma", "Y"))

        # Stage 1 and the state space (the principal subspace of the predicted future).
        self.future_mean_ = psi.mean(axis=0)
        predicted = eta @ ridge_solve(eta, psi - self.future_mean_, ridge)
        _, sv, Vt = np.linalg.svd(predicted, full_matrices=False)
        self.state_singular_values_ = sv / np.sqrt(len(predicted))
        keep = int(np.sum(sv >= float(params["state_tol"]) * sv[0])) if sv.size and sv[0] > 0 else 1
        self.state_basis_ = Vt[: max(1, min(keep, int(self.state_dim)))].T
        self.state_dim_ = self.state_basis_.shape[1]
        qbar = self._state(predicted + self.future_mean_)
        self.initial_state_ = qbar.mean(axis=0)
        spread = np.ptp(qbar[:, 1:], axis=0)
        self.state_low_ = qbar[:, 1:].min(axis=0) - 0.5 * spread
        self.state_high_ = qbar[:, 1:].max(axis=0) + 0.5 * spread

        # Kernel-Bayes-rule pieces.
        self.gamma_dim_ = gamma.shape[1]
        self._vech = np.triu_indices(self.gamma_dim_)
        self.kbr_reg_ = kbr_reg
        second = gamma.T @ gamma / len(gamma)
        lam = kbr_reg * np.trace(second) / len(second)
        self.stationary_inverse_ = np.linalg.inv(second + lam * np.eye(len(second)))

        # Stage 2 and the read-out, then refinement on filtered states (aggregated).
        next_state = self._state(psi_next)
        cross = _kron_rows(next_state, gamma)
        xi = np.hstack([cross, _kron_rows(gamma, gamma)[:, self._vech[0] * self.gamma_dim_ + self._vech[1]]])
        states = [qbar]
        self.dynamics_ = ridge_solve(_kron_rows(qbar, phi), xi, ridge)
        self.readout_ = ridge_solve(_kron_rows(qbar, phi), Y, ridge)
        for _ in range(int(params["refine"])):
            filtered = np.vstack([self._filter_states(seq)[k: seq.T - k] for seq in sequences])
            states.append(filtered)
            X2 = np.vstack([_kron_rows(q, phi) for q in states])
            self.dynamics_ = ridge_solve(X2, np.tile(xi, (len(states), 1)), ridge)
            self.readout_ = ridge_solve(_kron_rows(filtered, phi), Y, ridge)

    # ------------------------------------------------------------------ filtering
    def _condition(self, x: np.ndarray, gamma: np.ndarray) -> np.ndarray:
        """Next state from the input-conditioned extended state ``x @ W`` and ``gamma(a)``."""
        dq, g = self.initial_state_.shape[0], self.gamma_dim_
        xi = x @ self.dynamics_
        cross = xi[: dq * g].reshape(dq, g)
        if self.kbr == "stationary":
            q = cross @ (self.stationary_inverse_ @ gamma)
        else:
            second = np.zeros((g, g))
            second[self._vech] = xi[dq * g:]
            second = second + np.triu(second, 1).T
            w, V = np.linalg.eigh(second)
            w = np.maximum(w, 0.0)
            q = cross @ (V @ ((V.T @ gamma) / (w + self.kbr_reg_ * max(float(w.mean()), 1e-12))))
        if not (np.all(np.isfinite(q)) and q[0] > 0.05):
            q = cross[:, 0]  # the prediction before seeing the action, E[psi_{t+1} | h_t, o_t]
            if not (np.all(np.isfinite(q)) and q[0] > 0.05):
                return self.initial_state_.copy()
        q = q / q[0]
        q[1:] = np.clip(q[1:], self.state_low_, self.state_high_)
        return q

    def _filter_states(self, seq: Segment) -> np.ndarray:
        """The filtered state before each row (teacher forcing with the trajectory's actions)."""
        o, a = self._standardised(seq)
        phi, gamma = self.input_features_(o), self._gamma(a)
        q = self.initial_state_.copy()
        states = np.empty((seq.T, q.shape[0]))
        for t in range(seq.T):
            states[t] = q
            q = self._condition(np.kron(q, phi[t]), gamma[t])
        return states

    def _reset(self) -> None:
        self.state_ = self.initial_state_.copy()
        self._pending: np.ndarray | None = None

    def _act(self, observation: np.ndarray) -> np.ndarray:
        o = self.observation_scaler_(observation[None, :])
        x = np.kron(self.state_, self.input_features_(o)[0])
        self._pending = x
        return self.action_scaler_.inverse(x @ self.readout_)

    def _observe(self, action: np.ndarray) -> None:
        if self._pending is None:
            raise ValueError("observe(action) was called without a preceding act(observation)")
        gamma = self._gamma(self.action_scaler_(action[None, :]))[0]
        self.state_ = self._condition(self._pending, gamma)
        self._pending = None

    def predict_sequence(self, seq: Segment) -> np.ndarray:
        # Features of all rows at once, then the act/observe recursion.
        o, a = self._standardised(seq)
        phi, gamma = self.input_features_(o), self._gamma(a)
        q = self.initial_state_.copy()
        out = np.empty((seq.T, self.readout_.shape[1]))
        for t in range(seq.T):
            x = np.kron(q, phi[t])
            out[t] = x @ self.readout_
            q = self._condition(x, gamma[t])
        self.state_, self._pending = q, None
        return self.action_scaler_.inverse(out)
