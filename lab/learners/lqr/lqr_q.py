"""Q-learning for LQR (Bradtke 1993; 001 §2.2.1), with RLS or LSTD-Q policy evaluation.

``Q_K(x, u) = [x; u]^T H [x; u] + c`` is linear in the features of ``z z^T``, and satisfies
``r_t = Q_K(z_t) - gamma Q_K(z'_{t+1}) + const`` with ``z'_{t+1} = [x_{t+1}; -K x_{t+1}]``.
After each evaluation phase ``K <- H22^-1 H21`` (001 Eq. 5). See ``td_estimators`` for the
two estimators (RLS: Bradtke's; LSTD-Q: unbiased under process noise).
"""

from __future__ import annotations

import numpy as np

from lab.learners.lqr.policy_iteration import OnlinePolicyIteration
from lab.learners.lqr.quadratic import n_quadratic_features, quadratic_features, symmetric_from_theta
from lab.learners.lqr.td_estimators import TDLeastSquares


class QLearningLQR(OnlinePolicyIteration):
    """Bradtke's Q-learning policy iteration, acting online.

    Args (besides ``OnlinePolicyIteration``'s):
        estimator: ``"rls"`` or ``"lstd"``.
        initial_covariance: the RLS prior (see ``TDLeastSquares``).
    """

    def __init__(self, Q, R, K0, *, estimator: str = "rls", initial_covariance: float = 1e12, **kwargs):
        super().__init__(Q, R, K0, **kwargs)
        TDLeastSquares(1, gamma=self.gamma, method=estimator)  # validates the name now, not mid-trial
        self.estimator = estimator
        self.initial_covariance = float(initial_covariance)

    def _start_estimate(self) -> None:
        self._td = TDLeastSquares(n_quadratic_features(self.n + self.m), gamma=self.gamma, method=self.estimator,
                                  initial_covariance=self.initial_covariance)

    def _learn(self, x, u, x_next) -> None:
        scale = self.feature_scale
        psi = quadratic_features(np.concatenate([x, u]) / scale)
        psi_next = quadratic_features(np.concatenate([x_next, -self.K_ @ x_next]) / scale)
        self._td.update(psi, psi_next, self.cost(x, u))

    def q_matrix(self) -> np.ndarray:
        """The current estimate of ``H`` for the policy being evaluated."""
        return self.unscale(symmetric_from_theta(self._td.theta(), self.n + self.m), slice(None))

    def _improved_gain(self) -> np.ndarray | None:
        H = self.q_matrix()
        H22, H21 = H[self.n :, self.n :], H[self.n :, : self.n]
        if not np.all(np.linalg.eigvalsh(H22) > 0):
            return None  # not a minimum in u: no valid greedy policy from this estimate
        return np.linalg.solve(H22, H21)
