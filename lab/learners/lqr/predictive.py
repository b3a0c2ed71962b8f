"""Model-based predictive LQR through a measurement delay: 001's recipe for the arm-held pole
(§2.3). "The most trustworthy item to extract from a demonstration is the model of the pole
dynamics. [...] it was used in two ways, for calculating the policy as in (6), and in
state-predictive control with a Kalman filter to overcome the delays in visual information
processing. The model was learned incrementally in real-time by [...] RFWR".

The system is a set of independent *axes*, each a cart-pole in 001 Eq. (7)'s form: state
(x, x_dot, theta, theta_dot), command u, the acceleration of x. Per control step the learner is
given, for every axis, the measured (x, theta) of ``delay`` steps ago (in axis order:
x_1, theta_1, x_2, theta_2, ...) and acts. Per axis it

1. differentiates the measured stream (a Savitzky-Golay fit centred on each sample, so a
   sample is learned ``window // 2`` steps after it was measured) into x_dot, x_dd, theta_dot,
   theta_dd;
2. learns, incrementally with RFWR, the map from ``model_inputs`` to (x_dd, theta_dd):
   ``"pole"``, (theta, theta_dot, u), the structure of 001 Eq. (7) (the pole's motion does not
   depend on where the fingertip is), or ``"full"``, 001's listed mapping (x, x_dot, theta,
   theta_dot, u); u is either *observed*, u = x_dd from the measurements (001: "This could be remedied by
   'observing' the command u, i.e., by extracting u = x_dd from visual feedback"), or the
   *commanded* value, smoothed as the measurements are (001: "we could not learn such a model
   reliably");
3. every ``replan_every`` steps linearises the model upright at the origin (RFWR's local slopes
   at zero inputs), discretises it and computes the gain of 001 Eq. (6) from the Riccati
   solution of the learned model;
4. bridges the delay by one of ``delay_handling``:
   ``"predict"``: a Kalman filter on the delayed measurement rolled forward through the
   commands since (``lab.learners.lqr.delay``); ``"augment"``: 001's other option, the state
   augmented with the last ``delay`` commands and the Riccati gain of the augmented model;
   ``"ignore"``: the filtered delayed estimate is acted on as if it were current.

The derivatives come from the measurements alone, so their noise is in the regressors too: the
learned slopes are biased toward zero (errors in the variables), the less the more the
demonstration moves the pole (``tests/test_predictive_lqr.py``: 15 % low on a known axis).
Excitation must lie within the smoothing's band: commands that are white from step to step
are smoothed away and leave only their feedback part, collinear with the state.

Until a model is usable (no field active upright, or no stabilising Riccati solution) it
explores: Gaussian commands of ``exploration_std``. ``fit(demos)`` feeds a recorded
demonstration (or several) through the same pipeline, in order, as if it were being watched live.
"""

from __future__ import annotations

from collections import deque

import numpy as np
import scipy.linalg
import scipy.signal

from lab.learners.lqr.delay import DelayedStatePredictor
from lab.learners.lqr.policy_iteration import riccati_gain
from lab.learners.policy_id.policies import as_sequences
from lab.learners.rfwr import RFWR
from lab.policy import Policy

DELAY_HANDLING = ("predict", "augment", "ignore")
COMMAND_SOURCES = ("observed", "commanded")
# The model's inputs, as indices into (x, x_dot, theta, theta_dot, u), and their typical magnitudes.
MODEL_INPUTS = {"pole": (2, 3, 4), "full": (0, 1, 2, 3, 4)}
_INPUT_SCALES = np.array([0.05, 0.2, 0.05, 0.5, 5.0])


class _StreamDerivatives:
    """Savitzky-Golay value, first and second derivative of a scalar stream at the centre of
    the last ``window`` samples (quadratic fit)."""

    def __init__(self, window: int, dt: float):
        self.window = window
        self._filters = np.array([scipy.signal.savgol_coeffs(window, 2, deriv=k, delta=dt, use="dot") for k in range(3)])
        self._samples: deque[float] = deque(maxlen=window)

    def reset(self) -> None:
        self._samples.clear()

    def push(self, value: float) -> np.ndarray | None:
        self._samples.append(value)
        if len(self._samples) < self.window:
            return None
        return self._filters @ np.fromiter(self._samples, float, self.window)


def discretise(A_c: np.ndarray, B_c: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order-hold discretisation of ``x_dot = A_c x + B_c u``."""
    n, m = B_c.shape
    block = np.zeros((n + m, n + m))
    block[:n, :n], block[:n, n:] = A_c * dt, B_c * dt
    expm = scipy.linalg.expm(block)
    return expm[:n, :n], expm[:n, n:]


class PredictiveLQR(Policy):
    """001's model-based controller for delayed measurements (module docstring).

    Args:
        n_axes: independent axes (the arm-held pole has two, x and y).
        dt: control period (s). delay: measurement delay in control steps.
        Q, R: the per-axis cost on (x, x_dot, theta, theta_dot) and on u (the learner is told
            the cost, 001 §2).
        command_source: ``"observed"`` or ``"commanded"`` u in the model (see module docstring).
        model_inputs: ``"pole"`` or ``"full"`` (see module docstring).
        delay_handling: ``"predict"``, ``"augment"`` or ``"ignore"``.
        window: Savitzky-Golay window (odd, steps) for the derivatives.
        replan_every: steps between re-linearisations of the model.
        exploration_std: the commands' Gaussian exploration while no model is usable.
        process_noise, measurement_noise: the filter's trust, per axis (accelerations of x and
            theta; measurement noise of x and theta).
        rfwr: keyword arguments of each axis' RFWR model (defaults in ``__init__``: inputs
            normalised by typical magnitudes of (x, x_dot, theta, theta_dot, u), wide initial
            fields, init_D = 1, for a map that is nearly linear where the pole balances).
        seed: seeds the exploration.
    """

    def __init__(self, *, n_axes: int, dt: float, delay: int, Q, R: float, command_source: str = "observed",
                 model_inputs: str = "pole", delay_handling: str = "predict", window: int = 15, replan_every: int = 60,
                 exploration_std: float = 1.0, process_noise=(1.0, 3.0), measurement_noise=(0.003, 0.004),
                 action_limit: float = np.inf, rfwr: dict | None = None, seed: int = 0):
        if command_source not in COMMAND_SOURCES:
            raise ValueError(f"command_source must be one of {list(COMMAND_SOURCES)}, got {command_source!r}")
        if delay_handling not in DELAY_HANDLING:
            raise ValueError(f"delay_handling must be one of {list(DELAY_HANDLING)}, got {delay_handling!r}")
        if model_inputs not in MODEL_INPUTS:
            raise ValueError(f"model_inputs must be one of {list(MODEL_INPUTS)}, got {model_inputs!r}")
        if window < 5 or window % 2 == 0:
            raise ValueError(f"window must be an odd number of steps >= 5, got {window!r}")
        self.n_axes, self.dt, self.delay = n_axes, dt, delay
        self.Q = np.asarray(Q, dtype=np.float64)
        self.R = float(R)
        self.command_source, self.delay_handling = command_source, delay_handling
        self.window, self.replan_every = window, replan_every
        self.exploration_std, self.action_limit = exploration_std, action_limit
        self.process_noise, self.measurement_noise = process_noise, measurement_noise
        self.model_inputs, self._inputs = model_inputs, np.array(MODEL_INPUTS[model_inputs])
        settings = {"norm_in": tuple(_INPUT_SCALES[self._inputs]), "init_D": 1.0, "w_gen": 0.2, **(rfwr or {})}
        self.models = [RFWR(len(self._inputs), 2, **settings) for _ in range(n_axes)]
        self._rng = np.random.default_rng(seed)
        self._smoothing = scipy.signal.savgol_coeffs(window, 2, deriv=0, use="dot")
        self.samples_learned = 0
        self.gain_: np.ndarray | None = None  # the gain in force (None: exploring)
        self.model_: tuple[np.ndarray, np.ndarray] | None = None  # (A, B) per axis, discrete
        self.reset()

    # ------------------------------------------------------------------ trials
    def reset(self) -> None:
        """A new trial: the filter and the derivative streams restart; the models stay."""
        self._streams = [(_StreamDerivatives(self.window, self.dt), _StreamDerivatives(self.window, self.dt))
                         for _ in range(self.n_axes)]
        self._commands: deque[np.ndarray] = deque(maxlen=self.delay + 2 * self.window + 2)
        self._steps = 0
        self._predictor: DelayedStatePredictor | None = None
        self._started = False
        self._replan()

    def act(self, observation) -> np.ndarray:
        measured = np.asarray(observation, dtype=np.float64)
        self._learn_measurement(measured)
        if self._steps % self.replan_every == 0 and self._steps:
            self._replan()
        if self.gain_ is None:
            command = self.exploration_std * self._rng.standard_normal(self.n_axes)
        else:
            command = -self.gain_ @ self._state_for_control(measured)
        return np.clip(command, -self.action_limit, self.action_limit)

    def observe(self, action) -> None:
        action = np.atleast_1d(np.asarray(action, dtype=np.float64)).copy()
        self._commands.append(action)
        if self._predictor is not None:
            self._predictor.commanded(action)
        self._steps += 1

    def fit(self, demos) -> PredictiveLQR:
        """Learn from recorded trials (a ``lab.data.Demonstrations``, a ``Trajectory`` or a list
        of them), each in turn, the model learning on: a trial's observations (T, 2 n_axes)
        are the measurements as ``act`` would have received them, its actions (T, n_axes) the
        commands given after each. Returns self."""
        for trial in as_sequences(demos):
            self.reset()
            for measured, command in zip(trial.observations, trial.actions):
                self._learn_measurement(measured)
                self._commands.append(command.copy())
                self._steps += 1
            self.reset()
        return self

    # ---------------------------------------------------------------- learning
    def _learn_measurement(self, measured: np.ndarray) -> None:
        # The measurement arriving at step k is of step k - delay; the Savitzky-Golay centre of
        # the last `window` of them is step k - delay - window // 2.
        centre = self._steps - self.delay - self.window // 2
        for axis, (x_stream, theta_stream) in enumerate(self._streams):
            x = x_stream.push(measured[2 * axis])
            theta = theta_stream.push(measured[2 * axis + 1])
            if x is None or theta is None:
                continue
            if self.command_source == "observed":
                u = x[2]
            else:
                u = self._command_at(centre, axis)
                if u is None:
                    continue
            inputs = np.array([x[0], x[1], theta[0], theta[1], u])[self._inputs]
            self.models[axis].update(inputs, np.array([x[2], theta[2]]))
            self.samples_learned += 1

    def _command_at(self, step: int, axis: int) -> float | None:
        """The commanded u acting around ``step``'s instant, smoothed as the measurements are:
        the Savitzky-Golay value (the same window, centred there) of the commands' midpoints
        (the mean of the commands held over the steps before and after each instant, zero-order
        hold), if all are remembered. (Unsmoothed commands against smoothed accelerations
        would bias the fit toward zero: errors in the variables.)"""
        half = self.window // 2
        oldest, newest = step - half - 1, step + half  # the commands the midpoints need
        if oldest < 0 or newest > self._steps - 1 or self._steps - oldest > len(self._commands):
            return None
        held = np.array([self._commands[j - self._steps][axis] for j in range(oldest, newest + 1)])
        midpoints = 0.5 * (held[1:] + held[:-1])
        return float(self._smoothing @ midpoints)

    # ---------------------------------------------------------------- planning
    def slopes(self, axis: int) -> np.ndarray | None:
        """The learned model's slopes upright: d(x_dd, theta_dd) / d(x, x_dot, theta,
        theta_dot, u), 2 x 5 (0 for inputs not modelled), or None where no field is active."""
        _, J_inputs, active = self.models[axis].predict_with_jacobian(np.zeros(len(self._inputs)))
        if not active or not np.all(np.isfinite(J_inputs)):
            return None
        J = np.zeros((2, 5))
        J[:, self._inputs] = J_inputs
        return J

    def linearised_axis(self, axis: int) -> tuple[np.ndarray, np.ndarray] | None:
        """The learned model of ``axis`` upright, discretised: (A, B) on (x, x_dot, theta,
        theta_dot), or None where no trustworthy field is active."""
        J = self.slopes(axis)
        if J is None:
            return None
        A_c = np.zeros((4, 4))
        A_c[0, 1] = A_c[2, 3] = 1.0
        A_c[1], A_c[3] = J[0, :4], J[1, :4]
        B_c = np.array([[0.0], [J[0, 4]], [0.0], [J[1, 4]]])
        return discretise(A_c, B_c, self.dt)

    def _replan(self) -> None:
        models = [self.linearised_axis(a) for a in range(self.n_axes)]
        if any(m is None for m in models):
            return
        A = scipy.linalg.block_diag(*[m[0] for m in models])
        B = scipy.linalg.block_diag(*[m[1] for m in models])
        Q = scipy.linalg.block_diag(*[self.Q] * self.n_axes)
        R = self.R * np.eye(self.n_axes)
        try:
            if self.delay_handling == "augment":
                A_z, B_z, Q_z = _augmented(A, B, Q, self.delay)
                H = scipy.linalg.solve_discrete_are(A_z, B_z, Q_z, R)
                gain = riccati_gain(A_z, B_z, H, R, 1.0)
                closed = A_z - B_z @ gain if gain is not None else None
            else:
                H = scipy.linalg.solve_discrete_are(A, B, Q, R)
                gain = riccati_gain(A, B, H, R, 1.0)
                closed = A - B @ gain if gain is not None else None
        except (np.linalg.LinAlgError, ValueError):
            return
        if gain is None or np.max(np.abs(np.linalg.eigvals(closed))) >= 1.0:
            return
        self.gain_, self.model_ = gain, (A, B)
        self._make_predictor(A, B)

    def _make_predictor(self, A: np.ndarray, B: np.ndarray) -> None:
        n = A.shape[0]
        C = np.zeros((2 * self.n_axes, n))
        for axis in range(self.n_axes):
            C[2 * axis, 4 * axis] = C[2 * axis + 1, 4 * axis + 2] = 1.0
        qa, qt = self.process_noise
        ma, mt = self.measurement_noise
        W = scipy.linalg.block_diag(*[np.diag([1e-12, (qa * self.dt) ** 2, 1e-12, (qt * self.dt) ** 2])] * self.n_axes)
        V = np.diag([ma**2, mt**2] * self.n_axes)
        delay = 0 if self.delay_handling == "ignore" else self.delay
        previous = self._predictor
        self._predictor = DelayedStatePredictor(A, B, C, W, V, delay)
        if previous is not None and previous.delay == delay:  # carry the estimate and the remembered commands over
            self._predictor.continue_from(previous)
        elif delay:
            self._predictor.remember(list(self._commands)[-delay:])
        self._started = previous is not None and self._started

    def _state_for_control(self, measured: np.ndarray) -> np.ndarray:
        predictor = self._predictor
        if not self._started:  # first sight: believe it, at rest
            predictor.reset(predictor.C.T @ measured)
            if predictor.delay:
                predictor.remember(list(self._commands)[-predictor.delay:])
            self._started = True
        current = predictor.update(measured)
        if self.delay_handling != "augment":
            return current
        remembered = predictor.remembered_commands  # oldest first: u_{k-d} ... u_{k-1}
        return np.concatenate([predictor.delayed_estimate, *remembered])


def _augmented(A: np.ndarray, B: np.ndarray, Q: np.ndarray, delay: int):
    """The model whose state is (x_{k-d}, u_{k-d}, ..., u_{k-1}): 001's "the state of the
    system is augmented by delayed commands"; the cost stays on x."""
    n, m = B.shape
    size = n + delay * m
    A_z = np.zeros((size, size))
    B_z = np.zeros((size, m))
    A_z[:n, :n] = A
    if delay:
        A_z[:n, n : n + m] = B  # x_{k-d+1} = A x_{k-d} + B u_{k-d}
        for i in range(delay - 1):  # the shift register of remembered commands
            A_z[n + i * m : n + (i + 1) * m, n + (i + 1) * m : n + (i + 2) * m] = np.eye(m)
        B_z[n + (delay - 1) * m :, :] = np.eye(m)
    else:
        B_z[:n] = B
    Q_z = np.zeros((size, size))
    Q_z[:n, :n] = Q
    return A_z, B_z, Q_z + 1e-9 * np.eye(size)
