"""The arm-pole's demonstrator: a model of a person balancing the pole (001 §2.3: "A 30 second
long demonstration of pole balancing was provided by a human"; "humans use internal state in
pole balancing, i.e., their policy is partially based on non-observable variables").

The person sees what the robot's eyes see, ``vision_delay`` late (a human's own visuomotor
delay is of the same order, ~100-200 ms: Cabrera & Milton 2002), and moves the fingertip as the
robot would (the lab's stand-in for the person's hand is the arm itself). Their internal state:

- a forward model of the pole, 001 Eq. (7), with their own judgement of its length (off by a
  person's factor: humans misjudge a pole's dynamics);
- a Kalman filter on the delayed measurement with that model, and a prediction across the
  delay (``compensated_frames``) through their memory of the commands they gave since
  (efference copy);
- a feedback law on the predicted state and on the hand's accumulated excursion (an integral:
  people bring a drifting hand back to where they stand), the LQR gains of their model for
  their own cost weights (people differ in how stiffly they hold the pole and how far they let
  the hand wander);
- motor noise that grows with the command (signal-dependent noise: Harris & Wolpert 1998),
  correlated in time (AR(1)).

``person(env, seed)`` draws one person's parameters from ``PERSON_RANGES``; ``seed`` also
seeds their motor noise. The parameters were chosen so that people balance (tested: most 60 s
trials); they were not tuned against any learner.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from lab.domains.arm_pole.dynamics import discrete_upright_model
from lab.domains.arm_pole.vision import pole_coordinates
from lab.experts.lqr import lqr
from lab.learners.lqr.delay import DelayedStatePredictor
from lab.policy import Policy

# Ranges a person's parameters are drawn from, uniformly (ours; sources in the module docstring).
PERSON_RANGES = {
    "length_judgement": (0.95, 1.05),  # their model's pole length / the true length
    "position_weight": (5.0, 20.0),  # cost weight on the hand's excursion (per m^2)
    "angle_weight": (30.0, 80.0),  # cost weight on the tilt (per rad^2)
    "drift_weight": (20.0, 100.0),  # cost weight on the integral of the excursion (per m^2 s^2)
    "effort_weight": (0.005, 0.02),  # cost weight on the commanded acceleration
    "motor_noise": (0.2, 0.5),  # m/s^2, the constant part
    "noise_growth": (0.05, 0.15),  # the part proportional to |u|
}
# Frames of the delay a person predicts across, drawn uniformly. With 117 ms of delay on poles
# whose time constant is 0.2-0.3 s, under-predicting by a frame already dropped most poles in
# our trials (and a length misjudged by 15 %): the people who can balance this pole at all
# are the ones modelled here.
COMPENSATED_FRAMES = (7,)
NOISE_CORRELATION = 0.8  # AR(1) coefficient of the motor noise per frame (~80 ms time constant)
# The filter's trust: process noise (m/s^2 on x_dd, rad/s^2 on theta_dd) and measurement noise (m, rad).
PROCESS_NOISE = (1.0, 3.0)
MEASUREMENT_NOISE = (0.003, 0.004)


@dataclass(frozen=True)
class PersonParameters:
    length_judgement: float
    position_weight: float
    angle_weight: float
    drift_weight: float
    effort_weight: float
    motor_noise: float
    noise_growth: float
    compensated_frames: int

    @classmethod
    def draw(cls, rng: np.random.Generator) -> PersonParameters:
        values = {name: float(rng.uniform(lo, hi)) for name, (lo, hi) in PERSON_RANGES.items()}
        return cls(**values, compensated_frames=int(rng.choice(COMPENSATED_FRAMES)))


def axis_model(pole_length: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Both axes' upright models, block-diagonal: state (x, x_dot, theta_x, theta_x_dot, y,
    y_dot, theta_y, theta_y_dot), command (u_x, u_y)."""
    A, B = discrete_upright_model(pole_length, dt)
    return scipy.linalg.block_diag(A, A), scipy.linalg.block_diag(B, B)


# The measured coordinates of each axis within the 8-state: (x, theta_x, y, theta_y).
MEASURED = np.zeros((4, 8))
MEASURED[0, 0] = MEASURED[1, 2] = MEASURED[2, 4] = MEASURED[3, 6] = 1.0


def noise_covariances(dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Process (accelerations entering velocities over a step) and measurement covariances
    of ``PROCESS_NOISE`` and ``MEASUREMENT_NOISE``, both axes."""
    qa, qt = PROCESS_NOISE
    per_axis = np.diag([0.0, (qa * dt) ** 2, 0.0, (qt * dt) ** 2]) + 1e-12 * np.eye(4)
    ma, mt = MEASUREMENT_NOISE
    return scipy.linalg.block_diag(per_axis, per_axis), np.diag([ma**2, mt**2, ma**2, mt**2])


class Person(Policy):
    """A modelled person balancing the pole from the delayed stereo measurement (module docstring)."""

    def __init__(self, *, pole_length: float, dt: float, delay_frames: int, action_limit: float,
                 parameters: PersonParameters, seed: int = 0):
        self.parameters, self.pole_length, self.seed = parameters, pole_length, seed
        p = parameters
        A, B = axis_model(p.length_judgement * pole_length, dt)
        W, V = noise_covariances(dt)
        frames = min(p.compensated_frames, delay_frames)
        self.predictor = DelayedStatePredictor(A, B, MEASURED, W, V, delay=frames)
        # The feedback law: LQR of the model augmented with the excursion's integral per axis.
        n = A.shape[0]
        A_aug = np.zeros((n + 2, n + 2))
        A_aug[:n, :n], A_aug[n, 0], A_aug[n + 1, 4] = A, dt, dt
        A_aug[n, n] = A_aug[n + 1, n + 1] = 1.0
        B_aug = np.vstack([B, np.zeros((2, 2))])
        Q = np.diag([p.position_weight, 0.0, p.angle_weight, 0.0] * 2 + [p.drift_weight] * 2)
        self.K = lqr(A_aug, B_aug, Q, p.effort_weight * np.eye(2), discrete=True).K
        self.dt = dt
        self.action_limit = action_limit
        self.reset()

    def reset(self) -> None:
        self.predictor.reset()
        self._rng = np.random.default_rng(self.seed)
        self._noise = np.zeros(2)
        self._drift = np.zeros(2)  # the integral of the hand's excursion (x, y), m s
        self._started = False

    def act(self, observation: np.ndarray) -> np.ndarray:
        x, y, theta_x, theta_y = pole_coordinates(observation, self.pole_length)
        measured = np.array([x, theta_x, y, theta_y])
        if not self._started:  # first sight: believe it, at rest
            self.predictor.reset(MEASURED.T @ measured)
            self._started = True
        state = self.predictor.update(measured)
        self._drift += self.dt * state[[0, 4]]
        command = -self.K @ np.concatenate([state, self._drift])
        p = self.parameters
        scale = p.motor_noise + p.noise_growth * np.abs(command)
        self._noise = NOISE_CORRELATION * self._noise + np.sqrt(1 - NOISE_CORRELATION**2) * self._rng.standard_normal(2)
        return np.clip(command + scale * self._noise, -self.action_limit, self.action_limit)

    def observe(self, action: np.ndarray) -> None:
        self.predictor.commanded(action)  # what they remember doing


def person(env, *, seed: int = 0, parameters: PersonParameters | None = None) -> Person:
    """A person drawn by ``seed`` (or with ``parameters``) balancing ``env``'s pole."""
    base = env.unwrapped
    params = parameters or PersonParameters.draw(np.random.default_rng(seed))
    return Person(pole_length=base.config.pole_length, dt=base.dt, delay_frames=base.task.delay_frames,
                  action_limit=float(base.action_space.high[0]), parameters=params, seed=seed)
