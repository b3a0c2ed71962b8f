"""The receptive fields' kernels ``w = K(q)``, ``q = (x − c)ᵀ D (x − c)``: Gaussian
``exp(−q/2)`` and bisquare ``(1 − q/4)²`` for q < 4, and their derivatives in q."""

from __future__ import annotations

import numpy as np


def weight(kernel: str, q: np.ndarray) -> np.ndarray:
    """``K(q)`` for the kernel named ``kernel`` (one of ``constants.KERNELS``)."""
    if kernel == "gaussian":
        return np.exp(-0.5 * q)
    u = np.maximum(1.0 - 0.25 * q, 0.0)
    return u * u


def derivatives(kernel: str, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """dw/dq and d²w/dq² as functions of w (for w > 0)."""
    if kernel == "gaussian":
        return -0.5 * w, 0.25 * w
    return -0.5 * np.sqrt(w), np.full_like(w, 0.125)
