"""Least-squares policy evaluation for linear-in-features value functions.

Both estimators fit ``r_t ~ phi_t^T theta`` with ``phi_t = psi_t - gamma psi_{t+1}`` (plus a
free constant), the temporal-difference form of a Bellman equation:

- ``"rls"``: recursive least squares on ``phi_t`` (Bradtke 1993). Under process noise the next
  state's features ``psi_{t+1}`` carry noise, an errors-in-variables problem: biased.
- ``"lstd"``: LSTD, the instrumental-variable solution ``(sum psi_t phi_t^T) theta = sum psi_t r_t``
  with instruments ``psi_t``, which the next step's noise does not touch: unbiased
  (Bradtke & Barto 1996; LSTD-Q: Lagoudakis & Parr 2003).
"""

from __future__ import annotations

import numpy as np

from lab.learners.lqr.rls import RecursiveLeastSquares

ESTIMATORS = ("rls", "lstd")


class TDLeastSquares:
    """One policy-evaluation phase: feed transitions, then read ``theta()``.

    Args:
        n_features: length of ``psi`` (the constant is added here, last).
        gamma: discount in (0, 1].
        method: ``"rls"`` or ``"lstd"``.
        initial_covariance: the RLS prior ``P_0 = c I``; it must be negligible next to the data
            (quadratic features of a cart-pole span ~8 orders of magnitude; at 1e8 the prior
            still bent the estimate, 1e12 matches batch least squares).
    """

    def __init__(self, n_features: int, *, gamma: float, method: str = "rls", initial_covariance: float = 1e12):
        if method not in ESTIMATORS:
            raise ValueError(f"estimator must be one of {ESTIMATORS}, got {method!r}")
        self.method, self.gamma = method, float(gamma)
        self.n = n_features + 1
        if method == "rls":
            self._rls = RecursiveLeastSquares(self.n, initial_covariance=initial_covariance)
        else:
            self._M = np.zeros((self.n, self.n))
            self._b = np.zeros(self.n)

    def update(self, psi: np.ndarray, psi_next: np.ndarray, reward: float) -> None:
        phi = np.append(psi - self.gamma * psi_next, 1.0)  # the constant's coefficient is free
        if self.method == "rls":
            self._rls.update(phi, reward)
        else:
            instrument = np.append(psi, 1.0)
            self._M += np.outer(instrument, phi)
            self._b += instrument * reward

    def theta(self) -> np.ndarray:
        """Coefficients of ``psi`` (the constant dropped)."""
        if self.method == "rls":
            return self._rls.theta[:-1, 0].copy()
        return np.linalg.lstsq(self._M, self._b, rcond=None)[0][:-1]
