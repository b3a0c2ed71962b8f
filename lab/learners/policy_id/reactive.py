"""Reactive policies (000's baselines): the action from the current observation and the
previous action (and optionally ``lags`` more past pairs), with no latent state.

- ``MeanPolicy``: the training mean action, whatever is seen (000's "Mean" baseline).
- ``RidgePolicy``: linear ridge regression.
- ``KernelPolicy``: kernel ridge regression with an RBF kernel (median-heuristic bandwidth;
  exact up to ``exact_max_samples`` training rows, Nystroem or random Fourier features above),
  or Nadaraya-Watson kernel smoothing.

Inputs of row ``k`` are ``[o_k, o_{k-1}, ..., o_{k-lags}, a_{k-1}, ..., a_{k-1-lags}]`` (the
actions only with ``use_previous_action``). Only rows with a complete history train the
model; at the start of an episode the missing past is filled with the first observation and
the training mean action (our choice: "nothing known yet").
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
import scipy.linalg

from lab.learners.policy_id.policies import (
    AUTO,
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

__all__ = ["MeanPolicy", "RidgePolicy", "KernelPolicy", "median_bandwidth"]


class MeanPolicy(PolicyLearner):
    """The average training action, for every observation (the normalising baseline)."""

    def __init__(self) -> None:
        pass

    def _fit(self, sequences: list[Segment], params: dict[str, Any]) -> None:
        self.mean_action_ = np.concatenate([s.targets for s in sequences]).mean(axis=0)

    def _act(self, observation: np.ndarray) -> np.ndarray:
        return self.mean_action_.copy()

    def predict_sequence(self, seq: Segment) -> np.ndarray:
        return np.tile(self.mean_action_, (seq.T, 1))


class _Reactive(PolicyLearner):
    """Shared input construction and filtering (a window of past pairs) of reactive learners."""

    lags: Any
    use_previous_action: bool

    def memory_for(self, params: dict[str, Any]) -> int:
        return int(params["lags"]) + (1 if params["use_previous_action"] else 0)

    def min_length_for(self, params: dict[str, Any]) -> int:
        return self.memory_for(params) + 1

    def _length_reason(self, params: dict[str, Any]) -> str:
        return f"lags={params['lags']}, use_previous_action={params['use_previous_action']}"

    def _check_params(self) -> None:
        check_positive(self.lags, "lags", integer=True, allow_zero=True, allow_auto=True)
        if not isinstance(self.use_previous_action, bool):
            raise ValueError(f"use_previous_action must be a bool, got {self.use_previous_action!r}")

    def _raw_inputs(self, seq: Segment, lags: int, use_prev: bool, fill_action: np.ndarray) -> np.ndarray:
        """Input rows for every time step, padding the missing start of the history."""
        T = seq.T
        obs = np.concatenate([np.repeat(seq.observations[:1], lags, axis=0), seq.observations])
        cols = [obs[lags - j: lags - j + T] for j in range(lags + 1)]
        if use_prev:
            n_past = lags + 1
            act = np.concatenate([np.tile(fill_action, (n_past, 1)), seq.actions])
            cols += [act[n_past - 1 - j: n_past - 1 - j + T] for j in range(n_past)]
        return np.concatenate(cols, axis=1)

    def _training_rows(self, sequences: list[Segment], params: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
        lags, use_prev = int(params["lags"]), bool(params["use_previous_action"])
        skip = self.memory_for(params)
        self.fill_action_ = np.concatenate([s.actions for s in sequences]).mean(axis=0)
        X = np.concatenate([self._raw_inputs(s, lags, use_prev, self.fill_action_)[skip:] for s in sequences])
        Y = np.concatenate([s.targets[skip:] for s in sequences])
        self.lags_, self.use_previous_action_ = lags, use_prev
        return X, Y

    # Filtering: a short buffer of past observations and executed actions.
    def _reset(self) -> None:
        self._past_obs: list[np.ndarray] = []
        self._past_act: list[np.ndarray] = []
        self._pending: np.ndarray | None = None

    def _current_input(self, observation: np.ndarray) -> np.ndarray:
        lags = self.lags_
        first = self._past_obs[0] if self._past_obs else observation
        past_obs = ([first] * lags + self._past_obs)[-lags:] if lags else []
        parts = [observation, *reversed(past_obs)]
        if self.use_previous_action_:
            past_act = ([self.fill_action_] * (lags + 1) + self._past_act)[-(lags + 1):]
            parts += list(reversed(past_act))
        return np.concatenate(parts)

    def _act(self, observation: np.ndarray) -> np.ndarray:
        self._pending = observation
        return self._predict_inputs(self._current_input(observation)[None, :])[0]

    def _observe(self, action: np.ndarray) -> None:
        if self._pending is None:
            raise ValueError("observe(action) was called without a preceding act(observation)")
        keep = self.lags_ + 1
        self._past_obs = (self._past_obs + [self._pending])[-keep:]
        self._past_act = (self._past_act + [action])[-keep:]
        self._pending = None

    def predict_sequence(self, seq: Segment) -> np.ndarray:
        # Vectorised: the same inputs the act/observe loop builds, all rows at once.
        self._reset()
        X = self._raw_inputs(seq, self.lags_, self.use_previous_action_, self.fill_action_)
        out = self._predict_inputs(X)
        keep = self.lags_ + 1
        self._past_obs = list(seq.observations[-keep:])
        self._past_act = list(seq.actions[-keep:])
        return out

    def _predict_inputs(self, X: np.ndarray) -> np.ndarray:
        raise NotImplementedError


class RidgePolicy(_Reactive):
    """Linear ridge regression from (current observation, previous action [, lags]) to action.

    Inputs are standardised with the training statistics; the intercept is not penalised.

    Args:
        alpha: ridge penalty as a fraction of the mean input energy (scale-free), or "auto".
        lags: extra past (observation, action) pairs beyond the previous action, or "auto".
        use_previous_action: include ``a_{k-1}`` (000's reactive baselines do).
    """

    auto_grids: ClassVar[dict[str, tuple[Any, ...]]] = {
        "alpha": (1.0, 1e-1, 1e-2, 1e-3, 1e-4, 1e-6),
        "lags": (0, 1, 2, 4),
    }

    def __init__(self, alpha: float | str = 1e-4, *, lags: int | str = 0, use_previous_action: bool = True) -> None:
        self.alpha = alpha
        self.lags = lags
        self.use_previous_action = use_previous_action

    def _check_params(self) -> None:
        super()._check_params()
        check_positive(self.alpha, "alpha", allow_zero=True, allow_auto=True)

    def _fit(self, sequences: list[Segment], params: dict[str, Any]) -> None:
        X, Y = self._training_rows(sequences, params)
        self.input_scaler_ = Standardizer(X)
        Xs = self.input_scaler_(X)
        self.intercept_ = Y.mean(axis=0)
        self.coef_ = ridge_solve(Xs, Y - self.intercept_, float(params["alpha"]))

    def _predict_inputs(self, X: np.ndarray) -> np.ndarray:
        return self.input_scaler_(X) @ self.coef_ + self.intercept_


def median_bandwidth(X: np.ndarray, rng: np.random.Generator, max_points: int = 1000) -> float:
    """Median Euclidean distance between distinct rows of a random subset (the heuristic)."""
    if X.shape[0] > max_points:
        X = X[rng.choice(X.shape[0], size=max_points, replace=False)]
    sq = np.sum(X**2, axis=1)
    d2 = np.maximum(sq[:, None] + sq[None, :] - 2.0 * X @ X.T, 0.0)
    upper = d2[np.triu_indices(X.shape[0], k=1)]
    upper = upper[upper > 0]
    return float(np.sqrt(np.median(upper))) if upper.size else 1.0


def _sq_dists(X: np.ndarray, Z: np.ndarray) -> np.ndarray:
    return np.maximum(np.sum(X**2, 1)[:, None] + np.sum(Z**2, 1)[None, :] - 2.0 * X @ Z.T, 0.0)


def rbf_kernel(X: np.ndarray, Z: np.ndarray, bandwidth: float) -> np.ndarray:
    """``exp(-|x - z|^2 / (2 bandwidth^2))`` for all row pairs (computed in place: big Grams)."""
    K = X @ Z.T
    K *= 2.0
    K -= np.sum(X**2, 1)[:, None]
    K -= np.sum(Z**2, 1)[None, :]
    np.minimum(K, 0.0, out=K)
    K *= 1.0 / (2.0 * bandwidth**2)
    return np.exp(K, out=K)


class KernelPolicy(_Reactive):
    """Kernel regression from (current observation, previous action [, lags]) to action.

    RBF kernel ``k(x, y) = exp(-|x - y|^2 / (2 s^2))`` on standardised inputs, with ``s`` the
    median pairwise distance times ``bandwidth_scale``.

    Args:
        alpha: kernel ridge penalty (``(K + alpha I) c = y``), or "auto".
        bandwidth_scale: multiplies the median-heuristic bandwidth, or "auto".
        estimator: "ridge" (kernel ridge regression) or "nadaraya-watson" (kernel-weighted
            mean of the training actions; ``alpha`` unused).
        approximation: for kernel ridge, "exact", "nystroem", "rff" (random Fourier
            features), or "auto": exact up to ``exact_max_samples`` rows, Nystroem above.
        n_components: Nystroem landmarks or random features.
        lags, use_previous_action: the inputs (see the module docstring).
        seed: seeds the bandwidth subsample, the landmarks and the random features.
    """

    auto_grids: ClassVar[dict[str, tuple[Any, ...]]] = {
        "alpha": (1.0, 1e-1, 1e-2, 1e-3),
        "bandwidth_scale": (1.0, 0.5, 0.25, 0.1),
        "lags": (0, 1, 2, 4),
    }

    def __init__(self, alpha: float | str = 1e-2, *, bandwidth_scale: float | str = 1.0, estimator: str = "ridge",
                 approximation: str = "auto", n_components: int = 500, exact_max_samples: int = 2000,
                 lags: int | str = 0, use_previous_action: bool = True, seed: int = 0) -> None:
        self.alpha = alpha
        self.bandwidth_scale = bandwidth_scale
        self.estimator = estimator
        self.approximation = approximation
        self.n_components = n_components
        self.exact_max_samples = exact_max_samples
        self.lags = lags
        self.use_previous_action = use_previous_action
        self.seed = seed

    def _check_params(self) -> None:
        super()._check_params()
        check_positive(self.alpha, "alpha", allow_auto=True)
        check_positive(self.bandwidth_scale, "bandwidth_scale", allow_auto=True, within=BANDWIDTH_SCALE_RANGE)
        check_choice(self.estimator, "estimator", ("ridge", "nadaraya-watson"))
        check_choice(self.approximation, "approximation", ("auto", "exact", "nystroem", "rff"))
        check_positive(self.n_components, "n_components", integer=True)
        check_positive(self.exact_max_samples, "exact_max_samples", integer=True)
        check_seed(self.seed)

    def _cv_grids(self) -> dict[str, tuple[Any, ...]]:
        grids = super()._cv_grids()
        if self.estimator == "nadaraya-watson":
            grids.pop("alpha", None)  # no penalty to choose
        return grids

    def _resolve_for_data(self, sequences: list[Segment], params: dict[str, Any]) -> dict[str, Any]:
        if params["approximation"] != "auto" or params["estimator"] != "ridge":
            return params
        # The training rows of the whole set decide; the folds then use the same solver.
        skip = max(self.memory_for({**params, "lags": 0 if params["lags"] == AUTO else params["lags"]}), 0)
        rows = sum(max(s.T - skip, 0) for s in sequences)
        return {**params, "approximation": "exact" if rows <= self.exact_max_samples else "nystroem"}

    def _fit(self, sequences: list[Segment], params: dict[str, Any]) -> None:
        X, Y = self._training_rows(sequences, params)
        # Cross-validation shares, within a fold, what does not depend on the penalty.
        cache = self._fit_cache
        key = ("inputs", params["lags"], params["use_previous_action"], params["bandwidth_scale"])
        if cache is not None and key in cache:
            self.input_scaler_, Xs, self.bandwidth_ = cache[key]
        else:
            self.input_scaler_ = Standardizer(X)
            Xs = self.input_scaler_(X)
            self.bandwidth_ = median_bandwidth(Xs, generator(self.seed, 0)) * float(params["bandwidth_scale"])
            if cache is not None:
                cache[key] = (self.input_scaler_, Xs, self.bandwidth_)
        rng = generator(self.seed, 1)  # landmarks and random features
        self.intercept_ = Y.mean(axis=0)
        n = Xs.shape[0]
        if self.estimator == "nadaraya-watson":
            self.method_ = "nadaraya-watson"
            self.support_, self.targets_ = Xs, Y
            return
        alpha = float(params["alpha"])
        method = params["approximation"]
        if method == "auto":
            method = "exact" if n <= self.exact_max_samples else "nystroem"
        self.method_ = method
        Yc = Y - self.intercept_
        if method == "exact":
            gram_key = key + ("gram",)
            if cache is not None and gram_key in cache:
                K = cache[gram_key].copy()
            else:
                K = rbf_kernel(Xs, Xs, self.bandwidth_)
                if cache is not None:
                    cache[gram_key] = K.copy()
            K[np.diag_indices_from(K)] += alpha
            self.support_ = Xs
            self.dual_coef_ = scipy.linalg.cho_solve(scipy.linalg.cho_factor(K, lower=True, check_finite=False), Yc,
                                                     check_finite=False)
            return
        m = min(int(self.n_components), n) if method == "nystroem" else int(self.n_components)
        if method == "nystroem":
            landmarks = Xs[np.sort(rng.choice(n, size=m, replace=False))]
            Kmm = rbf_kernel(landmarks, landmarks, self.bandwidth_)
            w, V = np.linalg.eigh(Kmm)
            keep = w > 1e-10 * w.max()
            # Features k_m(x)^T V diag(w^-1/2): their inner products approximate the kernel.
            self.support_ = landmarks
            self.feature_map_ = V[:, keep] / np.sqrt(w[keep])
        else:
            self.rff_W_ = rng.standard_normal((Xs.shape[1], m)) / self.bandwidth_
            self.rff_b_ = rng.uniform(0.0, 2 * np.pi, size=m)
        Phi = self._features(Xs)
        self.coef_ = ridge_solve(Phi, Yc, alpha, relative=False)

    def _features(self, Xs: np.ndarray) -> np.ndarray:
        if self.method_ == "nystroem":
            return rbf_kernel(Xs, self.support_, self.bandwidth_) @ self.feature_map_
        return np.sqrt(2.0 / self.rff_W_.shape[1]) * np.cos(Xs @ self.rff_W_ + self.rff_b_)

    def _predict_inputs(self, X: np.ndarray) -> np.ndarray:
        Xs = self.input_scaler_(X)
        out = np.empty((Xs.shape[0], self.intercept_.shape[0]))
        for lo in range(0, Xs.shape[0], 2048):  # bounded memory for long trajectories
            chunk = Xs[lo: lo + 2048]
            if self.method_ == "nadaraya-watson":
                d2 = _sq_dists(chunk, self.support_) / (2 * self.bandwidth_**2)
                # Shift by the nearest neighbour's distance so weights never all underflow.
                w = np.exp(-(d2 - d2.min(axis=1, keepdims=True)))
                out[lo: lo + 2048] = (w @ self.targets_) / w.sum(axis=1, keepdims=True)
            elif self.method_ == "exact":
                K = rbf_kernel(chunk, self.support_, self.bandwidth_)
                out[lo: lo + 2048] = K @ self.dual_coef_ + self.intercept_
            else:
                out[lo: lo + 2048] = self._features(chunk) @ self.coef_ + self.intercept_
        return out
