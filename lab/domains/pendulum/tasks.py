"""The pendulum's task: swing up with limited torque and balance (001, Fig. 1a; Doya 2000).

State (theta, theta_dot) with theta = 0 upright, wrapped to [-pi, pi); command torque u with
|u| <= 5 N m, less than m g l, so the pendulum must be pumped up. Reward cos(theta), Doya
(2000)'s choice for this pendulum. No terminal state: trials run for ``episode_seconds``
(60 s in 001). ``info["up"]`` says whether theta is in the T_up interval.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lab.domains.pendulum import constants
from lab.domains.pendulum.physics import PendulumPhysics
from lab.envs import EnvConfig, MujocoEnv, Sensors, Task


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


class PendulumTask(Task):
    model_name = "pendulum"
    config_class = PendulumConfig
    physics_class = PendulumPhysics
    observation_channels = (
        Sensors("state", sensors=("angle", "angular_velocity"), labels=("theta", "theta_dot"), units=("rad", "rad/s")),
    )
    action_names = ("tau",)
    action_units = ("N m",)
    state_names = ("theta", "theta_dot")
    state_index = (0, 1)
    wrapped_states = ("theta",)
    wrapped_observations = ("theta",)
    supports_native = True  # the default state, observation and command path; no terminal state

    def initial_state(self, rng: np.random.Generator) -> np.ndarray:
        c = self.config
        return np.array([c.initial_angle + rng.uniform(-c.initial_angle_spread, c.initial_angle_spread), 0.0])

    def is_up(self, state: np.ndarray) -> bool:
        lo, hi = constants.UP_INTERVAL
        theta = state.item(0) if isinstance(state, np.ndarray) else state[0]
        return bool(lo <= theta <= hi)

    def reward(self, state: np.ndarray, action: np.ndarray) -> float:
        return float(np.cos(state[0]))

    def info(self, info: dict, physics: PendulumPhysics) -> None:
        info["up"] = self.is_up(info["state"])


class PendulumSwingUp(MujocoEnv):
    """``lab/Pendulum-v0``: swing the torque-limited pendulum up and balance it (``PendulumTask``).

    Doya's (2000) pendulum as 001 (Fig. 1a, §2.1) uses it: a 1 kg point mass 1 m from its hinge,
    viscous friction 0.01 N m s/rad, g = 9.81 m/s^2. The torque limit, 5 N m, is below
    m g l = 9.81 N m, so the pendulum must be pumped up.

    ## Action space

    ``Box(-5.0, 5.0, (1,), float64)``, the actuator's control range:

    | Num | Action | Min | Max | Actuator (joint) | Unit |
    |-----|--------|-----|-----|------------------|------|
    | 0 | ``tau``: torque at the hinge | -5 | 5 | ``torque`` (``hinge``) | N m |

    ## Observation space

    ``Box(-inf, inf, (2,), float64)``, one sensor group ``state``:

    | Num | Observation | Sensor | Unit |
    |-----|-------------|--------|------|
    | 0 | ``theta``: angle, 0 upright, wrapped to [-pi, pi) | ``angle`` | rad |
    | 1 | ``theta_dot``: angular velocity | ``angular_velocity`` | rad/s |

    The true state (``info["state"]``, ``env.state()``) has the same entries, without sensor
    noise or delay.

    ## Rewards

    ``cos(theta)`` of the true state after the step (Doya 2000's choice): 1 upright, -1 hanging.
    ``info["up"]`` says whether theta is in [-pi/2, pi/2], the interval 001's T_up counts.

    ## Starting state

    Hanging: ``theta = initial_angle + U(-initial_angle_spread, initial_angle_spread)``
    (pi +- 0.05 rad) and ``theta_dot = 0`` (001: "starting from hanging downward").
    ``reset(options={"state": s})`` starts from task state ``s`` exactly.

    ## Episode end

    No termination. Truncation: after ``episode_seconds * control_rate_hz`` steps (3600: 001's
    60 s trials at 60 Hz). A diverging simulation raises ``lab.sim.SimulationError``.

    The task keeps the default hooks (``supports_native``): without noise wrappers,
    ``lab.rollout.rollout`` runs a policy that has ``run_native`` in compiled code, with the
    same trajectory as the step-by-step loop.

    ## Arguments

    The fields of ``PendulumConfig`` (and ``EnvConfig``), as keyword arguments:
    ``lab.make("lab/Pendulum-v0", episode_seconds=30)``.

    | Parameter | Default | Description |
    |-----------|---------|-------------|
    | ``control_rate_hz`` | 60.0 | steps per second (001); must divide the 600 Hz physics rate |
    | ``episode_seconds`` | 60.0 | trial length (s, 001), which sets the time limit |
    | ``initial_angle`` | pi | centre of the start angle (rad) |
    | ``initial_angle_spread`` | 0.05 | half-width of the uniform start angle (rad) |
    | ``sensor_noise_std`` | {} | Gaussian noise per sensor name (``angle``, ``angular_velocity``) |
    | ``actuator_noise_std`` | 0.0 | Gaussian noise on the torque (N m) |
    | ``disturbance_std`` | {} | unmeasured Gaussian torque on a joint, ``{"hinge": std}`` (N m) |
    | ``observation_delay`` | 0.0 | seconds by which every sensor lags the state |
    | ``render_camera`` | "front" | camera of ``render()`` |
    | ``render_width``, ``render_height`` | 320, 240 | size of ``render()``'s frames (px) |

    ## Version history

    * v0: first version.
    """

    task_class = PendulumTask
