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
from lab.envs import EnvConfig, MujocoEnv, Sensors, Task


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


class CartPoleTask(Task):
    model_name = "cartpole"
    config_class = CartPoleConfig
    physics_class = CartPolePhysics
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


class CartPoleBalance(MujocoEnv):
    """``lab/CartPole-v0``: balance the pole by a horizontal force on the cart (``CartPoleTask``).

    Schaal's cart-pole (001, Fig. 1b, §2.2): a 0.15 kg pole whose centre of mass is 0.75 m
    from its pivot, on a 1.0 kg cart running on rails, controlled at 60 Hz.

    ## Action space

    ``Box(-50.0, 50.0, (1,), float64)``, the actuator's control range:

    | Num | Action | Min | Max | Actuator (joint) | Unit |
    |-----|--------|-----|-----|------------------|------|
    | 0 | ``F``: horizontal force on the cart | -50 | 50 | ``force`` (``slider``) | N |

    The limit is ours (``constants.MAX_FORCE``; 001 gives none). ``info["executed_action"]`` is
    the force applied: the command plus any ``actuator_noise_std``, clamped to the range.

    ## Observation space

    ``Box(-inf, inf, (4,), float64)``, one sensor group ``state``:

    | Num | Observation | Sensor | Unit |
    |-----|-------------|--------|------|
    | 0 | ``x``: cart position | ``cart_position`` | m |
    | 1 | ``x_dot``: cart velocity | ``cart_velocity`` | m/s |
    | 2 | ``theta``: pole angle, 0 upright, positive toward +x | ``pole_angle`` | rad |
    | 3 | ``theta_dot``: pole angular velocity | ``pole_angular_velocity`` | rad/s |

    The true state (``info["state"]``, ``env.state()``) has the same four entries, without
    sensor noise or delay.

    ## Rewards

    ``-(s^T Q s + R F^2)``: 001's one-step cost, with ``Q = diag(Q_diag)`` = diag(1.25, 1, 12,
    0.25) and ``R`` = 0.01, of the true state after the step and the force executed.

    ## Starting state

    ``x = x_dot = theta_dot = 0`` and ``theta ~ U(-initial_angle_spread, initial_angle_spread)``
    (0.1 rad). ``reset(options={"state": s})`` starts from task state ``s`` exactly.

    ## Episode end

    Termination: ``|theta| > fail_angle`` (12 degrees, Barto, Sutton & Anderson 1983) or
    ``|x| > rail_limit`` (2.4 m; the rails end at 2.5 m). Truncation: after
    ``episode_seconds * control_rate_hz`` steps (3600: 60 s at 60 Hz). A diverging simulation
    raises ``lab.sim.SimulationError``.

    ## Arguments

    The fields of ``CartPoleConfig`` (and ``EnvConfig``), as keyword arguments:
    ``lab.make("lab/CartPole-v0", episode_seconds=30)``.

    | Parameter | Default | Description |
    |-----------|---------|-------------|
    | ``control_rate_hz`` | 60.0 | steps per second (001); must divide the 600 Hz physics rate |
    | ``episode_seconds`` | 60.0 | episode length (s), which sets the time limit |
    | ``initial_angle_spread`` | 0.1 | half-width of the uniform start angle (rad) |
    | ``fail_angle`` | 0.2094 (12 degrees) | pole angle that ends the episode (rad) |
    | ``rail_limit`` | 2.4 | cart position that ends the episode (m) |
    | ``Q_diag`` | (1.25, 1.0, 12.0, 0.25) | state cost weights (001) |
    | ``R`` | 0.01 | force cost weight (001) |
    | ``sensor_noise_std`` | {} | Gaussian noise per sensor name, e.g. ``{"pole_angle": 0.005}`` |
    | ``actuator_noise_std`` | 0.0 | Gaussian noise on the force (N) |
    | ``disturbance_std`` | {} | unmeasured Gaussian force per joint (``slider``: N, ``hinge``: N m) |
    | ``observation_delay`` | 0.0 | seconds by which every sensor lags the state |
    | ``render_camera`` | "side" | camera of ``render()`` (``side`` or ``track``) |
    | ``render_width``, ``render_height`` | 320, 240 | size of ``render()``'s frames (px) |

    ## Version history

    * v0: first version.
    """

    task_class = CartPoleTask
