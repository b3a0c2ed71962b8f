"""Online policy iteration for linear-quadratic problems: the loop Q- and V-learning share.

The learner acts ``u = -K x + exploration``, learns from every transition, and every
``steps_per_iteration`` transitions improves ``K`` and starts a fresh estimate for the new
policy (Bradtke 1993). It has the policy face, so ``lab.rollout.rollout`` drives it through
one continuous trial; ``history_`` records ``K`` after every improvement.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lab.policy import Policy


@dataclass(frozen=True)
class Iteration:
    """The gain in force from transition ``step`` on (``accepted`` False: the estimate gave no
    valid improvement and the previous gain was kept)."""

    step: int
    K: np.ndarray
    accepted: bool = True


def riccati_gain(A: np.ndarray, B: np.ndarray, H: np.ndarray, R: np.ndarray, gamma: float) -> np.ndarray | None:
    """001 Eq. (6): ``K = gamma (R + gamma B^T H B)^-1 B^T H A``; None if the bracket is not
    positive definite (the value estimate is not a valid cost-to-go)."""
    M = R + gamma * B.T @ H @ B
    if not np.all(np.linalg.eigvalsh(0.5 * (M + M.T)) > 0):
        return None
    return gamma * np.linalg.solve(M, B.T @ H @ A)


class OnlinePolicyIteration(Policy):
    """Base class. Subclasses implement ``_start_estimate``, ``_learn`` and ``_improved_gain``.

    Args:
        Q, R: the one-step cost ``x^T Q x + u^T R u`` (the learner is told the reward, 001 §2).
        K0: the initial gain (a stabilising one for Q-learning, e.g. ``K_demo``).
        gamma: discount factor in (0, 1].
        exploration_std: standard deviation of the Gaussian exploration added to each command.
        steps_per_iteration: transitions per policy-evaluation phase (001: ~10 s at 60 Hz).
        seed: seeds the exploration noise.
        learn_from_executed: learn from the executed action reported by ``observe`` (True) or
            from the commanded one (False: imprecise execution then acts as process noise the
            learner must cope with, as on 001's robot).
        feature_scale: typical magnitudes of ``(x, u)`` (e.g. the demonstration's standard
            deviations). Quadratic features are built from ``z / feature_scale``: unscaled,
            a cart-pole's features span ~8 orders of magnitude and the least-squares problems
            lose most of their digits. Estimates are mapped back, so results do not depend on
            it except through conditioning. Default: no scaling.
    """

    def __init__(self, Q, R, K0, *, gamma: float = 1.0, exploration_std: float = 1.0,
                 steps_per_iteration: int = 600, seed: int = 0, learn_from_executed: bool = True,
                 feature_scale=None):
        self.Q = np.atleast_2d(np.asarray(Q, dtype=np.float64))
        self.R = np.atleast_2d(np.asarray(R, dtype=np.float64))
        self.K0 = np.atleast_2d(np.asarray(K0, dtype=np.float64))
        self.gamma = float(gamma)
        self.exploration_std = float(exploration_std)
        self.steps_per_iteration = int(steps_per_iteration)
        self.seed = seed
        self.learn_from_executed = bool(learn_from_executed)
        m, n = self.K0.shape
        if self.Q.shape != (n, n) or self.R.shape != (m, m):
            raise ValueError(f"Q must be ({n}, {n}) and R ({m}, {m}) for a ({m}, {n}) gain; got {self.Q.shape}, {self.R.shape}")
        if not 0 < self.gamma <= 1:
            raise ValueError(f"gamma must be in (0, 1], got {gamma}")
        if self.steps_per_iteration < 1 or self.exploration_std < 0:
            raise ValueError("steps_per_iteration must be >= 1 and exploration_std >= 0")
        self.n, self.m = n, m
        scale = np.ones(n + m) if feature_scale is None else np.asarray(feature_scale, dtype=np.float64).reshape(-1)
        if scale.shape != (n + m,) or not np.all(scale > 0):
            raise ValueError(f"feature_scale must be {n + m} positive numbers (x then u), got {feature_scale}")
        self.feature_scale = scale

    def unscale(self, H_scaled: np.ndarray, index: slice) -> np.ndarray:
        """``H`` of ``z^T H z`` from the ``H`` fitted on scaled features of ``z[index]``."""
        d = 1.0 / self.feature_scale[index]
        return H_scaled * np.outer(d, d)

    def cost(self, x: np.ndarray, u: np.ndarray) -> float:
        return float(x @ self.Q @ x + u @ self.R @ u)

    def reset(self) -> None:
        self.K_ = self.K0.copy()
        self.history_ = [Iteration(0, self.K_.copy())]
        self.transitions_ = 0
        self._rng = np.random.default_rng(self.seed)
        self._x = self._u = None
        self._phase_samples = 0
        self._start_estimate()

    def act(self, observation) -> np.ndarray:
        x = np.asarray(observation, dtype=np.float64)
        if self._x is not None:
            self._learn(self._x, self._u, x)
            self.transitions_ += 1
            self._phase_samples += 1
            if self._phase_samples >= self.steps_per_iteration:
                K = self._improved_gain()
                accepted = K is not None and bool(np.all(np.isfinite(K)))
                if accepted:
                    self.K_ = K
                self.history_.append(Iteration(self.transitions_, self.K_.copy(), accepted))
                self._phase_samples = 0
                self._start_estimate()
        u = -self.K_ @ x + self.exploration_std * self._rng.standard_normal(self.m)
        self._x, self._u = x, u
        return u

    def observe(self, action) -> None:
        if self.learn_from_executed:
            self._u = np.asarray(action, dtype=np.float64).reshape(self.m)

    # ------------------------------------------------------------ subclass hooks
    def _start_estimate(self) -> None:
        raise NotImplementedError

    def _learn(self, x: np.ndarray, u: np.ndarray, x_next: np.ndarray) -> None:
        raise NotImplementedError

    def _improved_gain(self) -> np.ndarray | None:
        raise NotImplementedError
