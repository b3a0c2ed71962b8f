"""A linear policy regressed from a demonstration whose teacher acted on delayed measurements
with internal state (001 §2.3): "a regression analysis for extracting the policy of a teacher
must find the appropriate time-alignment of observed current state and command(s) in the past.
This can become a numerically involved process as regressing a policy based on delayed
commands is endangered by singular regression matrices."

The features at step k are what a controller has then: the measurement (of ``delay`` steps ago)
``lag`` steps older still, its causal derivative (a Savitzky-Golay fit over the last
``derivative_window`` measurements, evaluated at the newest) and the last ``past_commands``
commands. ``fit`` chooses ``(lag, past_commands)`` among the candidates by the validation error
on the demonstration's last part (fitted on the rest), then refits on all of it by ordinary
least squares, as 001's linear regression; ``condition_number_`` reports how close to
singular the chosen regression was.
"""

from __future__ import annotations

from collections import deque
from itertools import product

import numpy as np
import scipy.signal

from lab.learners.policy_id.policies import as_sequences
from lab.policy import Policy


class LaggedLinearPolicy(Policy):
    """``u_k = W [measurement features, past commands, 1]`` (module docstring)."""

    def __init__(self, *, dt: float, lags=(0, 2, 4), past_commands=(0, 1, 3, 7), derivative_window: int = 5,
                 validation_fraction: float = 1 / 3, action_limit: float = np.inf):
        self.dt, self.lags, self.past_choices = dt, tuple(lags), tuple(past_commands)
        self.derivative_window = derivative_window
        self.validation_fraction, self.action_limit = validation_fraction, action_limit
        self._derivative = scipy.signal.savgol_coeffs(derivative_window, 2, deriv=1, delta=dt, pos=derivative_window - 1,
                                                      use="dot")
        self.lag_ = self.past_commands_ = None
        self.W_: np.ndarray | None = None
        self.condition_number_ = float("nan")
        self.validation_errors_: dict[tuple[int, int], float] = {}

    # ---------------------------------------------------------------- fitting
    def _features(self, measurements: np.ndarray, commands: np.ndarray, lag: int, past: int) -> tuple[np.ndarray, int]:
        """Feature rows for every step that has its history (from step ``first`` on)."""
        first = lag + self.derivative_window - 1 + past
        rows = []
        for k in range(first, len(measurements)):
            window = measurements[k - lag - self.derivative_window + 1 : k - lag + 1]
            rows.append(np.concatenate([measurements[k - lag], self._derivative @ window,
                                        commands[k - past : k][::-1].ravel(), [1.0]]))
        return np.array(rows), first

    def fit(self, demos) -> LaggedLinearPolicy:
        """Learn from one recorded trial (a ``lab.data.Demonstrations`` or list holding one
        ``Trajectory``, or the trajectory): its observations are the measurements, its actions
        the commands given after each (its lags reach across the trial, so it takes one). The
        alignment of measurement and past commands is chosen on the trial's last
        ``validation_fraction``. Returns self."""
        trials = as_sequences(demos)
        if len(trials) != 1:
            raise ValueError(f"demos: LaggedLinearPolicy learns from one trial (its lags reach across it); got {len(trials)}")
        measurements, commands = trials[0].observations, trials[0].actions
        split = int(round(len(measurements) * (1 - self.validation_fraction)))
        best = None
        for lag, past in product(self.lags, self.past_choices):
            X, first = self._features(measurements, commands, lag, past)
            Y = commands[first:]
            n_fit = split - first
            W = np.linalg.lstsq(X[:n_fit], Y[:n_fit], rcond=None)[0]
            error = float(np.mean((X[n_fit:] @ W - Y[n_fit:]) ** 2))
            self.validation_errors_[(lag, past)] = error
            if best is None or error < best[0]:
                best = (error, lag, past)
        _, self.lag_, self.past_commands_ = best
        X, first = self._features(measurements, commands, self.lag_, self.past_commands_)
        self.W_ = np.linalg.lstsq(X, commands[first:], rcond=None)[0].T
        self.condition_number_ = float(np.linalg.cond(X))
        self._n_commands = commands.shape[1]
        self.reset()
        return self

    # ----------------------------------------------------------------- acting
    def reset(self) -> None:
        if self.W_ is None:
            return
        history = self.lag_ + self.derivative_window
        self._measurements: deque[np.ndarray] = deque(maxlen=history)
        self._commands: deque[np.ndarray] = deque((np.zeros(self._n_commands) for _ in range(self.past_commands_)),
                                                  maxlen=max(self.past_commands_, 1))

    def act(self, observation) -> np.ndarray:
        if self.W_ is None:
            raise RuntimeError("fit the policy before acting")
        measured = np.asarray(observation, dtype=np.float64)
        if not self._measurements:  # the world existed before t = 0: at rest where first seen
            self._measurements.extend(measured.copy() for _ in range(self._measurements.maxlen))
        self._measurements.append(measured)
        recent = list(self._measurements)
        window = np.array(recent[len(recent) - self.lag_ - self.derivative_window : len(recent) - self.lag_])
        past = list(self._commands)[::-1][: self.past_commands_] if self.past_commands_ else []
        features = np.concatenate([recent[-1 - self.lag_], self._derivative @ window, *past, [1.0]])
        return np.clip(self.W_ @ features, -self.action_limit, self.action_limit)

    def observe(self, action) -> None:
        if self.past_commands_:
            self._commands.append(np.atleast_1d(np.asarray(action, dtype=np.float64)).copy())
