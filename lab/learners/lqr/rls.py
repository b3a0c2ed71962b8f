"""Recursive least squares, the estimator behind the LQR learners (Q, V and model).

``theta`` minimises ``sum_t lambda^(T-t) |y_t - phi_t^T theta|^2 + (theta - theta_0)^T P_0^{-1} (theta - theta_0)``,
updated one sample at a time in O(n^2). With ``P_0 = c I`` and ``c`` large it equals batch
least squares on the same rows (``tests/test_lqr_learning.py`` checks this).
"""

from __future__ import annotations

import numpy as np


class RecursiveLeastSquares:
    """Multi-output RLS.

    Args:
        n_features: length of the regressor ``phi``.
        n_outputs: length of the target ``y``.
        initial_covariance: ``P_0 = initial_covariance * I`` (a weak prior when large), or a
            full ``(n, n)`` matrix to continue an earlier regression (its inverse Gram matrix).
        initial_theta: ``theta_0`` (default zeros), shape ``(n_features, n_outputs)``.
        forgetting: ``lambda`` in (0, 1]; 1 keeps all data equally.
    """

    def __init__(self, n_features: int, n_outputs: int = 1, *, initial_covariance=1e6, initial_theta=None,
                 forgetting: float = 1.0):
        if not 0 < forgetting <= 1:
            raise ValueError(f"forgetting must be in (0, 1], got {forgetting}")
        P0 = np.asarray(initial_covariance, dtype=np.float64)
        self.P = P0 * np.eye(n_features) if P0.ndim == 0 else P0.copy()
        if self.P.shape != (n_features, n_features):
            raise ValueError(f"initial_covariance must be a scalar or ({n_features}, {n_features}), got {P0.shape}")
        theta = np.zeros((n_features, n_outputs)) if initial_theta is None else np.asarray(initial_theta, dtype=np.float64)
        self.theta = theta.reshape(n_features, n_outputs).copy()
        self.forgetting = float(forgetting)
        self.n_samples = 0

    def update(self, phi: np.ndarray, y) -> np.ndarray:
        """Add one row; returns the prediction error before the update."""
        phi = np.asarray(phi, dtype=np.float64)
        y = np.atleast_1d(np.asarray(y, dtype=np.float64))
        error = y - phi @ self.theta
        P_phi = self.P @ phi
        gain = P_phi / (self.forgetting + phi @ P_phi)
        self.theta += np.outer(gain, error)
        self.P = (self.P - np.outer(gain, P_phi)) / self.forgetting
        self.P = 0.5 * (self.P + self.P.T)  # keep it symmetric against round-off drift
        self.n_samples += 1
        return error
