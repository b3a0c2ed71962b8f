"""Model-based V-learning for LQR (001 §2.2.2).

A linear model ``x_{t+1} = A x_t + B u_t`` is regressed from the demonstration (``f_demo``) and
refined by recursive least squares with every new transition. Two ways to get the policy:

- ``ModelBasedVLearningLQR(planner="td")``: the value ``V_K(x) = x^T H x + c`` of the current
  policy is estimated from the observed costs by least-squares TD (RLS as Bradtke does for
  Q, or LSTD; ``estimator``), and the policy is improved through the model by 001 Eq. (6),
  ``K = gamma (R + gamma B^T H B)^-1 B^T H A``. Needs a stabilising initial policy (``K_demo``).
- ``planner="mental"``: no value is learned from experience; ``K`` comes from off-line policy
  iteration on the current model, starting from ``H = I`` ("mental simulation", Dyer &
  McReynolds 1970), so no stabilising policy is needed; re-planned after each phase with the
  refined model.
"""

from __future__ import annotations

import numpy as np

from lab.learners.lqr.policy_iteration import Iteration, OnlinePolicyIteration, riccati_gain
from lab.learners.lqr.quadratic import n_quadratic_features, quadratic_features, symmetric_from_theta
from lab.learners.lqr.rls import RecursiveLeastSquares
from lab.learners.lqr.td_estimators import TDLeastSquares


def offline_policy_iteration(A, B, Q, R, *, gamma: float = 1.0, H0=None, max_iterations: int = 100_000,
                             tol: float = 1e-12) -> tuple[np.ndarray, np.ndarray, list[np.ndarray]]:
    """Policy iteration on a model alone: ``K_k`` by Eq. (6) from ``H_k``, then
    ``H_{k+1} = Q + K_k^T R K_k + gamma (A - B K_k)^T H_k (A - B K_k)`` (one mental backup of
    the cost-to-go under ``K_k``), from ``H_0 = I`` by default. This is the Riccati difference
    iteration, which converges to the DARE solution from any PSD start when (A, B) is
    stabilisable, so no stabilising policy is required.

    Returns ``(K, H, gains)`` with the gain after every iteration in ``gains``; raises
    ``ValueError`` if it does not converge within ``max_iterations``.
    """
    A, B = np.atleast_2d(A), np.atleast_2d(B)
    Q, R = np.atleast_2d(Q), np.atleast_2d(R)
    H = np.eye(A.shape[0]) if H0 is None else np.asarray(H0, dtype=np.float64)
    gains = []
    for _ in range(max_iterations):
        K = riccati_gain(A, B, H, R, gamma)
        if K is None:
            raise ValueError("off-line policy iteration: R + gamma B^T H B is not positive definite")
        closed = A - B @ K
        H_next = Q + K.T @ R @ K + gamma * closed.T @ H @ closed
        gains.append(K)
        if not np.all(np.isfinite(H_next)):
            raise ValueError("off-line policy iteration diverged (is the model stabilisable?)")
        converged = np.linalg.norm(H_next - H) <= tol * max(1.0, np.linalg.norm(H))
        H = H_next
        if converged:
            return gains[-1], H, gains
    raise ValueError(f"off-line policy iteration did not converge in {max_iterations} iterations "
                     f"(last relative change of H above {tol:g}); is the model stabilisable?")


class ModelBasedVLearningLQR(OnlinePolicyIteration):
    """Model-based V-learning, acting online (shared arguments: ``OnlinePolicyIteration``).

    Args:
        A0, B0: the demonstration's model ``f_demo``.
        model_gram: ``X^T X`` of the demonstration's regressors; with it the online model
            update continues the demonstration's regression exactly (RLS from the batch
            solution with ``P_0 = (X^T X)^-1``). Without it a weak prior ``1e6 I`` is used.
        planner: ``"td"`` (V by least-squares TD + Eq. 6) or ``"mental"`` (off-line policy
            iteration on the refined model, from H = I).
        estimator: for ``planner="td"``, ``"rls"`` or ``"lstd"`` (see ``td_estimators``).
        backup: for ``planner="td"``, the next-state features in the TD regression:
            ``"model"`` backs up the policy's action ``-K x`` through the model,
            ``(A - B K) x`` (exact for every visited state: no noise enters), ``"sample"`` the
            observed next state and executed action (plain TD).
            On the cart-pole the sample backup's value estimate stays 15-45 % off after 600-9600
            transitions and Eq. (6) amplifies that, so ``"model"`` is the default.
        K0: the initial gain; for ``planner="mental"`` it may be None (computed from f_demo).
    """

    def __init__(self, Q, R, K0, A0, B0, *, model_gram=None, planner: str = "td", estimator: str = "lstd",
                 backup: str = "model", initial_covariance: float = 1e12, **kwargs):
        self.A0 = np.atleast_2d(np.asarray(A0, dtype=np.float64))
        self.B0 = np.atleast_2d(np.asarray(B0, dtype=np.float64))
        if backup not in ("model", "sample"):
            raise ValueError(f"backup must be 'model' or 'sample', got {backup!r}")
        self.backup = backup
        if planner not in ("td", "mental"):
            raise ValueError(f"planner must be 'td' or 'mental', got {planner!r}")
        self.planner = planner
        if K0 is None:
            if planner != "mental":
                raise ValueError("planner='td' needs a stabilising initial gain K0 (e.g. K_demo)")
            K0 = offline_policy_iteration(self.A0, self.B0, Q, R, gamma=kwargs.get("gamma", 1.0))[0]
        super().__init__(Q, R, K0, **kwargs)
        TDLeastSquares(1, gamma=self.gamma, method=estimator)  # validates the name now
        self.estimator = estimator
        self.model_gram = None if model_gram is None else np.asarray(model_gram, dtype=np.float64)
        self.initial_covariance = float(initial_covariance)

    def reset(self) -> None:
        n, m = self.n, self.m
        P0 = 1e6 * np.eye(n + m) if self.model_gram is None else np.linalg.inv(self.model_gram)
        self._model = RecursiveLeastSquares(n + m, n, initial_covariance=P0,
                                            initial_theta=np.hstack([self.A0, self.B0]).T)
        super().reset()

    def model(self) -> tuple[np.ndarray, np.ndarray]:
        """The current ``(A, B)``."""
        AB = self._model.theta.T
        return AB[:, : self.n], AB[:, self.n :]

    def _start_estimate(self) -> None:
        self._td = TDLeastSquares(n_quadratic_features(self.n), gamma=self.gamma, method=self.estimator,
                                  initial_covariance=self.initial_covariance)

    def _learn(self, x, u, x_next) -> None:
        self._model.update(np.concatenate([x, u]), x_next)  # the learned model sees the real next state
        if self.planner == "td":
            scale = self.feature_scale[: self.n]
            if self.backup == "model":
                # Back up the policy's own action through the model: the TD equation then holds
                # exactly for every visited state, so neither process noise nor exploration
                # enters the regression (exploration only serves the model's identification).
                A, B = self.model()
                u = -self.K_ @ x
                x_next = A @ x + B @ u
            self._td.update(quadratic_features(x / scale), quadratic_features(x_next / scale), self.cost(x, u))

    def value_matrix(self) -> np.ndarray:
        """The current estimate of ``H`` in ``V_K(x) = x^T H x + c``."""
        return self.unscale(symmetric_from_theta(self._td.theta(), self.n), slice(0, self.n))

    def _improved_gain(self) -> np.ndarray | None:
        A, B = self.model()
        if self.planner == "mental":
            try:
                return offline_policy_iteration(A, B, self.Q, self.R, gamma=self.gamma)[0]
            except ValueError:
                return None
        return riccati_gain(A, B, self.value_matrix(), self.R, self.gamma)


__all__ = ["Iteration", "ModelBasedVLearningLQR", "offline_policy_iteration"]
