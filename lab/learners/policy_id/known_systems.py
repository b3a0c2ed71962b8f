"""Linear policies with a known optimal predictor, to measure identification against.

A policy identified from data can be no better than the steady-state Kalman predictor of the
system that generated the data; here that system is known, so the one-step error of every
estimate can be put over the optimum's:

- open loop (``random_innovation_policy``, ``slow_observations``, ``simulate_policy``): an
  innovation-form policy ``a = C z + D o + e``, ``z' = A z + B o + K e`` with a stable predictor
  ``A - K C``, driven by slow AR(1) observations the actions do not feed back into. The optimal
  one-step error is the innovation ``e``, of standard deviation ``noise``.
- closed loop (``random_plant``, ``lqg_controller``, ``closed_loop``): an LQG controller
  (python-control's LQR gain, the steady-state Kalman filter) acting on a random plant with
  action noise, so the observations respond to past actions, the learning-from-demonstration
  case. The optimal one-step error is the action noise.

Used by ``tests/test_n4sid.py`` and ``experiments/n4sid_optimum.py``.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

__all__ = ["closed_loop", "lqg_controller", "random_innovation_policy", "random_plant", "simulate_policy",
           "slow_observations"]


def random_innovation_policy(rng: np.random.Generator, order: int = 3, n_observations: int = 2,
                             n_actions: int = 1, radius: float = 0.95, predictor_radius: float = 0.9):
    """``(A, B, C, D, K)`` with ``A``'s spectral radius in [0.5, ``radius``] and the predictor
    ``A - K C`` of radius below ``predictor_radius``: drawn again until it is (an unstable
    predictor's innovation is not the process's, and then not the floor)."""
    while True:
        A = rng.standard_normal((order, order))
        A *= rng.uniform(0.5, radius) / np.max(np.abs(np.linalg.eigvals(A)))
        B = rng.standard_normal((order, n_observations))
        C = rng.standard_normal((n_actions, order))
        D = rng.standard_normal((n_actions, n_observations))
        K = 0.3 * rng.standard_normal((order, n_actions))
        if np.max(np.abs(np.linalg.eigvals(A - K @ C))) < predictor_radius:
            return A, B, C, D, K


def slow_observations(rng: np.random.Generator, T: int, dim: int, scale: float, phi: float = 0.9) -> np.ndarray:
    """Stationary AR(1) observations of standard deviation ``scale`` and pole ``phi``: slow and
    strong, as a policy's are, so a predictor started from ``z = 0`` has a long start-up."""
    o = np.zeros((T, dim))
    x = rng.standard_normal(dim)
    for t in range(T):
        o[t] = scale * x
        x = phi * x + np.sqrt(1.0 - phi**2) * rng.standard_normal(dim)
    return o


def simulate_policy(system, observations: np.ndarray, rng: np.random.Generator, noise: float) -> np.ndarray:
    """The actions of innovation-form ``system`` from ``z = 0`` on ``observations``, innovations
    of standard deviation ``noise``."""
    A, B, C, D, K = system
    e = noise * rng.standard_normal((observations.shape[0], C.shape[0]))
    z, actions = np.zeros(A.shape[0]), np.zeros((observations.shape[0], C.shape[0]))
    for t, o in enumerate(observations):
        actions[t] = C @ z + D @ o + e[t]
        z = A @ z + B @ o + K @ e[t]
    return actions


def random_plant(rng: np.random.Generator, n: int = 4, p: int = 2, m: int = 1):
    """A controllable, observable, stable random plant ``(A, B, C)`` (spectral radius 0.8-0.97)."""
    import control

    while True:
        A = rng.standard_normal((n, n))
        A *= rng.uniform(0.8, 0.97) / np.max(np.abs(np.linalg.eigvals(A)))
        B, C = rng.standard_normal((n, m)), rng.standard_normal((p, n))
        if np.linalg.matrix_rank(control.ctrb(A, B)) == n and np.linalg.matrix_rank(control.obsv(A, C)) == n:
            return A, B, C


def lqg_controller(A, B, C, W, V):
    """The LQG controller of plant ``x' = A x + B a + w``, ``o = C x + v`` (``E[w w'] = W``,
    ``E[v v'] = V``) as a policy in innovation form (observations in, actions out).

    LQR gain L (Q = I, R = I) from python-control, steady-state Kalman filter gain M;
    ``a_t = -L xhat_{t|t} + nu_t``. With ``z_t = xhat_{t|t-1}``: ``a = Cc z + Dc o + nu``,
    ``z' = Ac z + Bc o + Kc nu``; returns ``(Ac, Bc, Cc, Dc, Kc)``.
    """
    import control

    n = A.shape[0]
    L, _, _ = control.dlqr(A, B, np.eye(n), np.eye(B.shape[1]))
    P = scipy.linalg.solve_discrete_are(A.T, C.T, W, V)
    M = P @ C.T @ np.linalg.inv(C @ P @ C.T + V)
    Cc, Dc = -L @ (np.eye(n) - M @ C), -L @ M
    Ac, Bc = A @ (np.eye(n) - M @ C) + B @ Cc, A @ M + B @ Dc
    return Ac, Bc, Cc, Dc, B


def closed_loop(plant, controller, W, V, nu: float, T: int, rng: np.random.Generator):
    """``T`` steps of ``controller`` on ``plant`` from rest, action noise of standard deviation
    ``nu``: the observations, the executed actions and the controller's expected actions."""
    A, B, C = plant
    Ac, Bc, Cc, Dc, Kc = controller
    Wc, Vc = np.linalg.cholesky(W), np.linalg.cholesky(V)
    x, z = np.zeros(A.shape[0]), np.zeros(A.shape[0])
    obs, act, mean = np.zeros((T, C.shape[0])), np.zeros((T, B.shape[1])), np.zeros((T, B.shape[1]))
    for t in range(T):
        o = C @ x + Vc @ rng.standard_normal(C.shape[0])
        expected = Cc @ z + Dc @ o
        a = expected + nu * rng.standard_normal(B.shape[1])
        obs[t], act[t], mean[t] = o, a, expected
        z = Ac @ z + Bc @ o + Kc @ (a - expected)
        x = A @ x + B @ a + Wc @ rng.standard_normal(A.shape[0])
    return obs, act, mean
