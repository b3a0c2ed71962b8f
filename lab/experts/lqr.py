"""Linear-quadratic regulators: gains from (A, B) or from a linearised MJCF model.

Riccati solutions come from python-control (``control.lqr`` / ``control.dlqr``), which wrap
SLICOT/SciPy solvers. ``continuous_from_discrete`` inverts the zero-order-hold
discretisation, so a model linearised by MuJoCo at the control rate can be compared with
textbook continuous-time equations.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from lab.angles import wrap_angle
from lab.policy import Policy


@dataclass(frozen=True)
class LQRSolution:
    """``K`` with ``u = -K x``, the Riccati solution ``S`` (cost-to-go ``x^T S x``) and the
    closed-loop eigenvalues."""

    K: np.ndarray
    S: np.ndarray
    closed_loop_eigenvalues: np.ndarray


def _as_matrix(value, shape: tuple[int, int], name: str) -> np.ndarray:
    arr = np.atleast_2d(np.asarray(value, dtype=np.float64))
    if arr.shape == (1, 1) and shape[0] == shape[1] and shape[0] > 1:
        raise ValueError(f"{name} must be {shape}, got a scalar")
    if arr.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite")
    return arr


def lqr(A, B, Q, R, *, discrete: bool) -> LQRSolution:
    """Infinite-horizon LQR for ``x' = A x + B u`` (continuous) or ``x_{k+1} = A x_k + B u_k``.

    Cost ``sum/integral of x^T Q x + u^T R u``. ``Q`` and ``R`` may be given as diagonals.
    """
    A = np.atleast_2d(np.asarray(A, dtype=np.float64))
    n = A.shape[0]
    A = _as_matrix(A, (n, n), "A")
    B = np.asarray(B, dtype=np.float64)
    if B.ndim not in (1, 2) or B.shape[0] != n:
        raise ValueError(f"B must have shape ({n}, m) for a {n}-state A, got {B.shape}")
    B = B.reshape(n, -1)
    m = B.shape[1]
    B = _as_matrix(B, (n, m), "B")
    Q = np.diag(Q) if np.ndim(Q) == 1 else Q
    Q = _as_matrix(Q, (n, n), "Q")
    R = np.diag(np.atleast_1d(R)) if np.ndim(R) <= 1 else R
    R = _as_matrix(R, (m, m), "R")
    import control  # here, not at the top: it takes seconds to import (matplotlib, scipy.signal)

    solve = control.dlqr if discrete else control.lqr
    K, S, E = solve(A, B, Q, R)
    return LQRSolution(K=np.asarray(K), S=np.asarray(S), closed_loop_eigenvalues=np.asarray(E))


def continuous_from_discrete(A_d, B_d, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """The continuous-time ``(A, B)`` whose zero-order-hold discretisation over ``dt`` is ``(A_d, B_d)``.

    ``expm(dt [[A, B], [0, 0]]) = [[A_d, B_d], [0, I]]``, so the matrix logarithm of the right
    side, divided by ``dt``, recovers ``A`` and ``B`` (principal branch; fine while ``dt``
    times the fastest mode is well below pi).
    """
    A_d = np.asarray(A_d, dtype=np.float64)
    B_d = np.asarray(B_d, dtype=np.float64).reshape(A_d.shape[0], -1)
    n, m = B_d.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n], M[:n, n:], M[n:, n:] = A_d, B_d, np.eye(m)
    L = scipy.linalg.logm(M) / dt
    if np.max(np.abs(L.imag)) > 1e-8 * max(1.0, np.max(np.abs(L.real))):
        raise ValueError("discrete model has no real matrix logarithm (dt too large for its fastest mode?)")
    L = L.real
    return L[:n, :n], L[:n, n:]


def discrete_from_continuous(A, B, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order-hold discretisation of ``x' = A x + B u`` over ``dt``."""
    A = np.asarray(A, dtype=np.float64)
    B = np.asarray(B, dtype=np.float64).reshape(A.shape[0], -1)
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n], M[:n, n:] = A, B
    E = scipy.linalg.expm(M * dt)
    return E[:n, :n], E[:n, n:]


class LQRPolicy(Policy):
    """``u = u_ref - K (o - x_ref)``, clipped to the actuator limits.

    Args:
        K: gain, shape (m, n).
        x_ref, u_ref: the operating point (defaults: zeros).
        action_low, action_high: actuator limits (defaults: unbounded).
        angle_index: indices of observation entries that are angles; their error is wrapped
            to [-pi, pi) so a pendulum at theta = 2 pi counts as upright.
    """

    def __init__(
        self,
        K,
        *,
        x_ref=None,
        u_ref=None,
        action_low=None,
        action_high=None,
        angle_index: Sequence[int] = (),
    ):
        self.K = np.atleast_2d(np.asarray(K, dtype=np.float64))
        m, n = self.K.shape
        self.x_ref = np.zeros(n) if x_ref is None else np.asarray(x_ref, dtype=np.float64).reshape(n)
        self.u_ref = np.zeros(m) if u_ref is None else np.asarray(u_ref, dtype=np.float64).reshape(m)
        self.action_low = np.full(m, -np.inf) if action_low is None else np.asarray(action_low, dtype=np.float64)
        self.action_high = np.full(m, np.inf) if action_high is None else np.asarray(action_high, dtype=np.float64)
        self.angle_index = list(angle_index)

    def act(self, observation) -> np.ndarray:
        error = np.asarray(observation, dtype=np.float64) - self.x_ref
        if error.shape != self.x_ref.shape:
            raise ValueError(f"observation must have shape {self.x_ref.shape}, got {error.shape}")
        if self.angle_index:
            error[self.angle_index] = wrap_angle(error[self.angle_index])
        return np.clip(self.u_ref - self.K @ error, self.action_low, self.action_high)
