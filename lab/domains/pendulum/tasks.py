"""The pendulum's task: swing up with limited torque and balance (001, Fig. 1a; Doya 2000).

State (theta, theta_dot) with theta = 0 upright, wrapped to [-pi, pi); command torque u with
|u| <= 5 N m, less than m g l, so the pendulum must be pumped up. Reward cos(theta), Doya
(2000)'s choice (REFERENCES.md: "Reward usually cos theta"). No terminal state: trials run
for ``episode_seconds`` (60 s in 001). ``info["up"]`` says whether theta is in the T_up interval.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lab.domains.pendulum import constants
from lab.domains.pendulum.physics import PendulumPhysics
from lab.envs import EnvConfig, MujocoEnv, Sensors


@dataclass(frozen=True)
class PendulumConfig(EnvConfig):
    """Pendulum settings. The default start is hanging (001: "starting from hanging downward")
    with a small uniform perturbation so that seeds differ."""

    control_rate_hz: float = constants.CONTROL_RATE_HZ
    episode_seconds: float = constants.TRIAL_SECONDS
    initial_angle: float = np.pi  # theta(0) centre, rad
    initial_angle_spread: float = 0.05  # theta(0) ~ centre + U(-spread, spread), theta_dot(0) = 0
    render_camera: str = "front"

    LIMITS = {"initial_angle_spread": "angle-spread"}


class PendulumSwingUp(PendulumPhysics, MujocoEnv):
    model_name = "pendulum"
    config_class = PendulumConfig
    observation_channels = (
        Sensors("state", sensors=("angle", "angular_velocity"), labels=("theta", "theta_dot"), units=("rad", "rad/s")),
    )
    action_names = ("tau",)
    action_units = ("N m",)
    state_names = ("theta", "theta_dot")
    state_index = (0, 1)
    wrapped_states = ("theta",)
    wrapped_observations = ("theta",)

    def initial_state(self, rng: np.random.Generator) -> np.ndarray:
        c = self.config
        return np.array([c.initial_angle + rng.uniform(-c.initial_angle_spread, c.initial_angle_spread), 0.0])

    def is_up(self, state: np.ndarray) -> bool:
        lo, hi = constants.UP_INTERVAL
        theta = state.item(0) if isinstance(state, np.ndarray) else state[0]
        return bool(lo <= theta <= hi)

    def reward(self, state: np.ndarray, action: np.ndarray) -> float:
        return float(np.cos(state[0]))

    def _info(self, state=None):
        info = super()._info(state)
        info["up"] = self.is_up(info["state"])
        return info
