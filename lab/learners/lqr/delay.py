"""State prediction across a measurement delay: a steady-state Kalman filter of a linear model
fed measurements ``delay`` steps old, rolled forward through the commands issued since (a
Smith predictor in state-space form). 001 §2.3 bridges its vision's 120 ms "with a Kalman
filter" in "state-predictive control"; the lab's modelled demonstrator uses the same
machinery with its own (misjudged) model.

Per control step: ``x_now = predictor.update(y)`` with the measurement that just arrived (of
the state ``delay`` steps ago), act on ``x_now``, then ``predictor.commanded(u)`` with the
command issued.
"""

from __future__ import annotations

from collections import deque

import numpy as np
import scipy.linalg


def kalman_gain(A: np.ndarray, C: np.ndarray, W: np.ndarray, V: np.ndarray) -> np.ndarray:
    """The steady-state Kalman gain of ``x' = A x + w``, ``y = C x + v`` (w ~ N(0, W),
    v ~ N(0, V)), from the filter's Riccati equation (the measurement-update form)."""
    P = scipy.linalg.solve_discrete_are(A.T, C.T, W, V)
    return P @ C.T @ np.linalg.inv(C @ P @ C.T + V)


class DelayedStatePredictor:
    """The current state of ``x' = A x + B u + w`` from measurements ``y = C x + v`` that are
    ``delay`` control steps old.

    Args:
        A, B, C: the model (``n x n``, ``n x m``, ``p x n``).
        W, V: process and measurement noise covariances (the filter's trust in each).
        delay: whole control steps between a state and its measurement's arrival.
    """

    def __init__(self, A, B, C, W, V, delay: int):
        self.A, self.B, self.C = (np.atleast_2d(np.asarray(M, dtype=np.float64)) for M in (A, B, C))
        n, m = self.B.shape
        if self.A.shape != (n, n) or self.C.shape[1] != n:
            raise ValueError(f"A must be {n}x{n} and C have {n} columns; got A {self.A.shape}, C {self.C.shape}")
        if not (isinstance(delay, (int, np.integer)) and delay >= 0):
            raise ValueError(f"delay must be a whole number of steps >= 0, got {delay!r}")
        self.L = kalman_gain(self.A, self.C, np.atleast_2d(W), np.atleast_2d(V))
        self.delay = int(delay)
        self.reset()

    def reset(self, x0=None) -> None:
        """Start from the estimate ``x0`` (default 0) of the state ``delay`` steps ago, no
        commands issued since."""
        n, m = self.B.shape
        self._prior = np.zeros(n) if x0 is None else np.asarray(x0, dtype=np.float64).copy()
        self._posterior = self._prior.copy()
        self._commands: deque[np.ndarray] = deque(np.zeros(m) for _ in range(self.delay))

    def update(self, y) -> np.ndarray:
        """Correct the delayed estimate with ``y`` and return the predicted current state."""
        prior = self._prior
        self._posterior = prior + self.L @ (np.asarray(y, dtype=np.float64) - self.C @ prior)
        x = self._posterior
        for u in self._commands:  # oldest first: the commands issued since the measured instant
            x = self.A @ x + self.B @ u
        return x

    @property
    def delayed_estimate(self) -> np.ndarray:
        """The filtered estimate of the state ``delay`` steps ago."""
        return self._posterior.copy()

    @property
    def remembered_commands(self) -> list[np.ndarray]:
        """The commands issued since the measured instant, oldest first (``delay`` of them)."""
        return list(self._commands)

    def remember(self, commands) -> None:
        """Take ``commands`` (oldest first) as the ones issued since the measured instant, each
        pushing out the oldest remembered one, without moving the estimate: a predictor started
        partway into a trial whose commands another part of the learner kept."""
        for command in commands:
            self._commands.append(command)
            self._commands.popleft()

    def continue_from(self, other: DelayedStatePredictor) -> None:
        """Carry ``other``'s estimate and remembered commands over (a re-planned model's new
        predictor goes on from where the old one was); the delays must agree."""
        if other.delay != self.delay:
            raise ValueError(f"cannot continue from a predictor with delay {other.delay}; this one's is {self.delay}")
        self._prior, self._posterior, self._commands = other._prior, other._posterior, other._commands

    def commanded(self, u) -> None:
        """Record the command just issued (advancing the delayed estimate by one step)."""
        u = np.atleast_1d(np.asarray(u, dtype=np.float64)).copy()
        if self.delay:
            oldest = self._commands.popleft()
            self._commands.append(u)
        else:
            oldest = u
        self._prior = self.A @ self._posterior + self.B @ oldest
