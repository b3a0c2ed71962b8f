"""Doya's torque-limited pendulum (001, Fig. 1a; constants from Doya 2000).

State (theta, theta_dot) with theta = 0 upright, wrapped to [-pi, pi); command torque u with
|u| <= 5 N m, less than m g l, so the pendulum must be pumped up. Reward cos(theta), Doya
(2000)'s choice (REFERENCES.md: "Reward usually cos theta"). No terminal state: trials run
for ``episode_seconds`` (60 s in 001). ``info["up"]`` says whether theta is in the T_up interval.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lab.angles import wrap_angle
from lab.envs.base import EnvConfig, MujocoEnv
from lab.paper_facts import PENDULUM


@dataclass(frozen=True)
class PendulumConfig(EnvConfig):
    """Pendulum settings. The default start is hanging (001: "starting from hanging downward")
    with a small uniform perturbation so that seeds differ."""

    control_rate_hz: float = PENDULUM.control_rate_hz
    episode_seconds: float = PENDULUM.trial_seconds
    initial_angle: float = np.pi  # theta(0) centre, rad
    initial_angle_spread: float = 0.05  # theta(0) ~ centre + U(-spread, spread), theta_dot(0) = 0
    render_camera: str = "front"


class PendulumEnv(MujocoEnv):
    model_name = "pendulum"
    config_class = PendulumConfig
    observation_sensors = ("angle", "angular_velocity")
    observation_names = ("theta", "theta_dot")  # measured by the sensors above
    state_names = ("theta", "theta_dot")
    state_index = (0, 1)
    units = {"theta": "rad", "theta_dot": "rad/s", "tau": "N m"}
    action_names = ("tau",)

    def angle(self) -> float:
        """Pole angle wrapped to [-pi, pi), 0 upright."""
        return float(wrap_angle(self._physics.data.joint("hinge").qpos[0]))

    def angular_velocity(self) -> float:
        return float(self._physics.data.joint("hinge").qvel[0])

    def state(self) -> np.ndarray:
        state = super().state()
        state[0] = wrap_angle(state[0])
        return state

    def observation_from_readings(self, readings: np.ndarray) -> np.ndarray:
        readings = readings.copy()
        readings[0] = wrap_angle(readings[0])
        return readings

    def initial_state(self, rng: np.random.Generator) -> np.ndarray:
        c = self.config
        return np.array([c.initial_angle + rng.uniform(-c.initial_angle_spread, c.initial_angle_spread), 0.0])

    def is_up(self, state: np.ndarray) -> bool:
        lo, hi = PENDULUM.up_interval
        return bool(lo <= state[0] <= hi)

    def reward(self, state: np.ndarray, action: np.ndarray) -> float:
        return float(np.cos(state[0]))

    def _info(self):
        info = super()._info()
        info["up"] = self.is_up(info["state"])
        return info
