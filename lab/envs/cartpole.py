"""Schaal's cart-pole (001, Fig. 1b): balance a pole on a cart by a horizontal force.

State (x, x_dot, theta, theta_dot), theta = 0 upright; command F (N); 60 Hz. The reward is
the negative one-step cost of the paper, -(s^T Q s + R F^2), on the true state and the force
actually executed. An episode fails when the pole passes ``fail_angle`` or the cart leaves
the rails.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lab.envs.base import EnvConfig, MujocoEnv
from lab.paper_facts import CARTPOLE


@dataclass(frozen=True)
class CartPoleConfig(EnvConfig):
    """Cart-pole settings. ``fail_angle`` and ``rail_limit`` follow Barto, Sutton & Anderson
    (1983), 12 degrees and 2.4 m; 001 does not give them."""

    control_rate_hz: float = CARTPOLE.control_rate_hz
    episode_seconds: float = 60.0
    initial_angle_spread: float = 0.1  # theta(0) ~ U(-spread, spread) rad, other states 0
    fail_angle: float = np.deg2rad(12.0)
    rail_limit: float = 2.4
    Q_diag: tuple[float, ...] = CARTPOLE.Q_diag
    R: float = CARTPOLE.R
    render_camera: str = "side"


class CartPoleEnv(MujocoEnv):
    model_name = "cartpole"
    config_class = CartPoleConfig
    observation_sensors = ("cart_position", "cart_velocity", "pole_angle", "pole_angular_velocity")
    observation_names = ("x", "x_dot", "theta", "theta_dot")  # measured by the sensors above
    state_names = ("x", "x_dot", "theta", "theta_dot")
    state_index = (0, 2, 1, 3)  # MuJoCo's [qpos, qvel] is (x, theta, x_dot, theta_dot)
    units = {"x": "m", "x_dot": "m/s", "theta": "rad", "theta_dot": "rad/s", "F": "N"}
    action_names = ("F",)

    # Named accessors of the true physics (dm_control style).
    def cart_position(self) -> float:
        return float(self._physics.data.joint("slider").qpos[0])

    def cart_velocity(self) -> float:
        return float(self._physics.data.joint("slider").qvel[0])

    def pole_angle(self) -> float:
        return float(self._physics.data.joint("hinge").qpos[0])

    def pole_angular_velocity(self) -> float:
        return float(self._physics.data.joint("hinge").qvel[0])

    # Task.
    def initial_state(self, rng: np.random.Generator) -> np.ndarray:
        spread = self.config.initial_angle_spread
        return np.array([0.0, 0.0, rng.uniform(-spread, spread), 0.0])

    def cost(self, state: np.ndarray, action: np.ndarray) -> float:
        """The paper's one-step cost r = s^T Q s + u^T R u."""
        return float(np.dot(np.asarray(self.config.Q_diag) * state, state) + self.config.R * float(np.dot(action, action)))

    def reward(self, state: np.ndarray, action: np.ndarray) -> float:
        return -self.cost(state, action)

    def failed(self, state: np.ndarray) -> bool:
        return bool(abs(state[2]) > self.config.fail_angle or abs(state[0]) > self.config.rail_limit)
