"""The cart-pole's task: balance the pole by a horizontal force (001, Fig. 1b).

State (x, x_dot, theta, theta_dot), theta = 0 upright; command F (N); 60 Hz. The reward is
the negative one-step cost of the paper, -(s^T Q s + R F^2), on the true state and the force
actually executed. An episode fails when the pole passes ``fail_angle`` or the cart leaves
the rails.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lab.domains.cartpole import constants
from lab.domains.cartpole.physics import CartPolePhysics
from lab.envs import EnvConfig, MujocoEnv, Sensors


@dataclass(frozen=True)
class CartPoleConfig(EnvConfig):
    """Cart-pole settings; the defaults' sources are in ``constants``."""

    control_rate_hz: float = constants.CONTROL_RATE_HZ
    episode_seconds: float = 60.0
    initial_angle_spread: float = 0.1  # theta(0) ~ U(-spread, spread) rad, other states 0
    fail_angle: float = constants.FAIL_ANGLE
    rail_limit: float = constants.RAIL_LIMIT
    Q_diag: tuple[float, ...] = constants.Q_DIAG
    R: float = constants.R
    render_camera: str = "side"

    LIMITS = {"initial_angle_spread": "angle-spread", "fail_angle": "positive", "rail_limit": "positive",
              "Q_diag": "non-negative", "R": "positive"}


class CartPoleBalance(CartPolePhysics, MujocoEnv):
    model_name = "cartpole"
    config_class = CartPoleConfig
    observation_channels = (
        Sensors("state", sensors=("cart_position", "cart_velocity", "pole_angle", "pole_angular_velocity"),
                labels=("x", "x_dot", "theta", "theta_dot"), units=("m", "m/s", "rad", "rad/s")),
    )
    action_names = ("F",)
    action_units = ("N",)
    state_names = ("x", "x_dot", "theta", "theta_dot")
    state_index = (0, 2, 1, 3)  # MuJoCo's [qpos, qvel] is (x, theta, x_dot, theta_dot)

    def initial_state(self, rng: np.random.Generator) -> np.ndarray:
        spread = self.config.initial_angle_spread
        return np.array([0.0, 0.0, rng.uniform(-spread, spread), 0.0])

    def cost(self, state: np.ndarray, action: np.ndarray) -> float:
        """The paper's one-step cost r = s^T Q s + u^T R u."""
        config = self.config
        if self.__dict__.get("_cost_config") is not config:  # the weights, made once per config
            self._q_diag = np.asarray(config.Q_diag)
            self._q_list = self._q_diag.tolist()
            self._cost_config = config
        q_diag = self._q_diag
        if (type(state) is np.ndarray and type(action) is np.ndarray and action.size == 1
                and state.shape == q_diag.shape and state.dtype == np.float64):
            # In Python floats, the same operations in the same order as the array expression
            # below (np.dot of a few numbers sums them one by one from 0.0, unfused), at a
            # fraction of its call overhead; u^T u of a single force is its square exactly.
            sq = 0.0
            for q, x in zip(self._q_list, state.tolist()):
                sq += (q * x) * x
            u = action.item()
            return float(sq + config.R * (u * u))
        return float(np.dot(q_diag * state, state) + config.R * float(np.dot(action, action)))

    def reward(self, state: np.ndarray, action: np.ndarray) -> float:
        return -self.cost(state, action)

    def failed(self, state: np.ndarray) -> bool:
        return bool(abs(state[2]) > self.config.fail_angle or abs(state[0]) > self.config.rail_limit)
