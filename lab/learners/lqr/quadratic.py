"""Quadratic forms as linear features: ``z^T H z = quadratic_features(z) @ theta``.

Features are the upper triangle of ``z z^T`` (``(n (n + 1)) / 2`` of them, Bradtke 1993); an
off-diagonal coefficient carries ``2 H_ij``, which ``symmetric_from_theta`` undoes.
"""

from __future__ import annotations

import numpy as np


def n_quadratic_features(n: int) -> int:
    return n * (n + 1) // 2


def quadratic_features(z: np.ndarray) -> np.ndarray:
    """Upper triangle of ``z z^T``, row by row; for a batch ``(T, n)`` returns ``(T, n(n+1)/2)``."""
    z = np.asarray(z, dtype=np.float64)
    i, j = np.triu_indices(z.shape[-1])
    return z[..., i] * z[..., j]


def symmetric_from_theta(theta: np.ndarray, n: int) -> np.ndarray:
    """The symmetric ``H`` with ``z^T H z = quadratic_features(z) @ theta``."""
    theta = np.asarray(theta, dtype=np.float64).reshape(-1)
    if theta.size != n_quadratic_features(n):
        raise ValueError(f"theta must have {n_quadratic_features(n)} entries for n = {n}, got {theta.size}")
    i, j = np.triu_indices(n)
    H = np.zeros((n, n))
    H[i, j] = theta
    return (H + H.T) / 2.0  # diagonal stays theta_ii, off-diagonals become theta_ij / 2
