"""The slotcar's task: race laps on the 14 m track (000 §4.1, Fig. 2).

Command: the motor's supply, 0–255 (000: "a number between 0 and 255"), at 10 Hz. Observation:
the hood IMU, gyro (rad/s) then accelerometer (m/s²), each in the car's frame; 000's learners
use the gyro's yaw rate (``gyro_z``). The state is MuJoCo's whole ``[qpos, qvel]`` (the car's
x, y, z, yaw, roll, pitch and the rear axle's angle, then their rates). Reward: metres of
progress along the slot in the step (the track-direction speed times the step). The episode
fails when the car de-slots (``SlotcarPhysics.deslotted``). ``info`` carries the true arc
position, the laps completed, the lap progress so far and whether the car is in the slot.

The imprecision 000 describes (Fig. 2B: replaying the expert's commands drifts out of phase)
comes from the physics (wheelspin, the tail sliding, dynamic braking) and the default seeded
noise: the motor's supply varies step to step (``actuator_noise_std``, counts), the track's
bumps push the car (``disturbance_std``, N on the car's x and y), and the IMU is noisy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from lab.domains.slotcar import constants
from lab.domains.slotcar.physics import JOINTS, SlotcarPhysics
from lab.envs import Camera, EnvConfig, MujocoEnv, Sensors, Task


@dataclass(frozen=True)
class SlotcarConfig(EnvConfig):
    """Slotcar settings; 000's 5000 steps at 10 Hz are the default episode. ``start_spread``:
    the start's arc position is drawn from U(0, spread) m (0: on the start line)."""

    control_rate_hz: float = constants.CONTROL_RATE_HZ
    episode_seconds: float = 500.0
    sensor_noise_std: dict = field(default_factory=lambda: dict(constants.IMU_NOISE_STD))
    actuator_noise_std: float = constants.SUPPLY_NOISE_COUNTS
    disturbance_std: dict = field(default_factory=lambda: {"x": constants.BUMP_FORCE_STD, "y": constants.BUMP_FORCE_STD})
    start_spread: float = 0.0
    render_camera: str = constants.OVERHEAD_CAMERA
    render_width: int = 640
    render_height: int = 360

    LIMITS = {"start_spread": "non-negative"}


class SlotcarTask(Task):
    model_name = "slotcar"
    config_class = SlotcarConfig
    physics_class = SlotcarPhysics
    observation_channels = (
        Sensors("imu", sensors=("gyro", "accelerometer"),
                labels=("gyro_x", "gyro_y", "gyro_z", "accel_x", "accel_y", "accel_z"),
                units=("rad/s",) * 3 + ("m/s^2",) * 3),
    )
    action_names = ("command",)
    action_units = ("counts",)
    state_names = JOINTS + tuple(f"{name}_dot" for name in JOINTS)
    state_index = tuple(range(2 * len(JOINTS)))

    @property
    def track(self):
        """The track raced on (the physics' own)."""
        return self.physics.track

    def initial_state(self, rng: np.random.Generator) -> np.ndarray:
        """At rest on the slot at arc position U(0, start_spread), heading along it."""
        return self.state_on_slot(rng.uniform(0.0, self.config.start_spread) if self.config.start_spread > 0 else 0.0)

    def state_on_slot(self, s: float) -> np.ndarray:
        """The state of the car at rest in the slot at arc position ``s`` (m), heading along it:
        where a race marshal puts a de-slotted car back (``reset(options={"state": ...})``)."""
        x, y, heading = self.track.pose(s)
        state = np.zeros(len(self.state_names))
        state[[0, 1, 3]] = x, y, heading
        return state

    def reward(self, state: np.ndarray, action: np.ndarray) -> float:
        """Progress along the slot in one step (m): the velocity along the track's heading at
        the car's arc position, times the control period."""
        heading = self.track.heading(self.track.nearest(float(state[0]), float(state[1]))[0])
        along = state[7] * math.cos(heading) + state[8] * math.sin(heading)
        return float(along / self.config.control_rate_hz)

    def failed(self, state: np.ndarray) -> bool:
        return self.physics.deslotted()

    def before_reset(self, physics: SlotcarPhysics) -> None:
        self._progress = None

    def info(self, info: dict, physics: SlotcarPhysics) -> None:
        s = physics.arc_position()
        if self._progress is None:  # the episode's first reading: progress counts from here
            self._last_s, self._progress = s, 0.0
        self._progress += self.track.arc_step(self._last_s, s)
        self._last_s = s
        info.update(arc_position=s, progress=self._progress, laps=int(self._progress // self.track.length),
                    in_slot=not physics.deslotted())


class SlotcarSeenTask(SlotcarTask):
    """The race with the overhead camera's view in the observation too (a ``Dict``: ``imu`` and
    ``overhead``), a frame of the whole track every control step, small enough for a policy on
    pixels (160x90) and rendered once per step, for learners that watch the car as the expert
    does."""

    observation_channels = SlotcarTask.observation_channels + (
        Camera(constants.OVERHEAD_CAMERA, constants.OBSERVED_FRAME[0], constants.OBSERVED_FRAME[1]),)


class SlotcarRace(MujocoEnv):
    """``lab/Slotcar-v0``: race laps on the slot track by the motor's supply (``SlotcarTask``).

    Boots & Fox's slot car (000, §4.1, Fig. 2): a 1:32 car with a 6-axis IMU on its hood, guided
    by a pin in the slot of a 14 m track, commanded at 10 Hz. The car, motor and layout are ours
    (``constants``; ``models/slotcar/README.md``).

    ## Action space

    ``Box(0.0, 255.0, (1,), float64)``, the actuator's control range:

    | Num | Action | Min | Max | Actuator (joint) | Unit |
    |-----|--------|-----|-----|------------------|------|
    | 0 | ``command``: the motor's supply (255 = full, 0 = brake) | 0 | 255 | ``motor`` (``axle``) | counts |

    000: "a number between 0 and 255". The motor is MuJoCo's ``dcmotor``; at zero supply it
    brakes dynamically. ``info["executed_action"]`` is the supply applied: the command plus the
    default ``actuator_noise_std`` (4 counts), clamped to the range.

    ## Observation space

    ``Box(-inf, inf, (6,), float64)``, one sensor group ``imu`` (site ``imu`` on the hood):

    | Num | Observation | Sensor | Unit |
    |-----|-------------|--------|------|
    | 0-2 | ``gyro_x``, ``gyro_y``, ``gyro_z``: angular velocity in the car's frame | ``gyro`` | rad/s |
    | 3-5 | ``accel_x``, ``accel_y``, ``accel_z``: acceleration in the car's frame | ``accelerometer`` | m/s^2 |

    000's learners see only ``gyro_z``, the yaw rate (``lab.envs.selection.select_observations``).
    The true state (``info["state"]``) is MuJoCo's whole ``[qpos, qvel]``: ``x``, ``y``, ``z``,
    ``yaw``, ``roll``, ``pitch``, ``axle``, then the same names with ``_dot``.

    ## Rewards

    Metres of progress along the slot in the step: the car's velocity along the track's heading
    at its position, times the control period.

    ## Starting state

    At rest in the slot, heading along it, at arc position ``U(0, start_spread)`` m from the
    start line (default 0: on the line). ``reset(options={"state": s})`` starts from ``s``;
    ``env.unwrapped.task.state_on_slot(s)`` is the state at rest at arc position ``s``.

    ## Episode end

    Termination: the car de-slots (``SlotcarPhysics.deslotted``: the guide lifts above the
    surface, passes a wall, or swivels more than 45 degrees from the track's heading).
    Truncation: after ``episode_seconds * control_rate_hz`` steps (5000, 000's run at 10 Hz).
    ``info`` also holds ``arc_position`` (m from the start line), ``progress`` (m since the
    reset), ``laps`` and ``in_slot``.

    ## Arguments

    The fields of ``SlotcarConfig`` (and ``EnvConfig``), as keyword arguments:
    ``lab.make("lab/Slotcar-v0", episode_seconds=30)``. The default noise is the seeded
    imprecision of 000 Fig. 2B (replaying the expert's commands drifts out of phase).

    | Parameter | Default | Description |
    |-----------|---------|-------------|
    | ``control_rate_hz`` | 10.0 | steps per second (000); must divide the 500 Hz physics rate |
    | ``episode_seconds`` | 500.0 | episode length (s), which sets the time limit |
    | ``start_spread`` | 0.0 | range of the start's arc position (m) |
    | ``sensor_noise_std`` | {"gyro": 0.05, "accelerometer": 0.3} | IMU noise (rad/s, m/s^2) |
    | ``actuator_noise_std`` | 4.0 | Gaussian noise on the supply, step to step (counts) |
    | ``disturbance_std`` | {"x": 0.02, "y": 0.02} | the track's bumps: Gaussian force on the car (N) |
    | ``observation_delay`` | 0.0 | seconds by which the IMU lags the state |
    | ``render_camera`` | "overhead" | camera of ``render()`` (``overhead`` or ``chase``) |
    | ``render_width``, ``render_height`` | 640, 360 | size of ``render()``'s frames (px) |

    ## Version history

    * v0: first version.
    """

    task_class = SlotcarTask


class SlotcarRaceSeen(MujocoEnv):
    """``lab/SlotcarSeen-v0``: the race, observing the overhead camera's frames too (``SlotcarSeenTask``).

    The task of ``lab/Slotcar-v0`` (``SlotcarRace``) with the view the expert drives by added to
    the observation, for learners that watch the car from above.

    ## Action space

    As ``lab/Slotcar-v0``: ``Box(0.0, 255.0, (1,), float64)``, the motor's supply (counts).

    ## Observation space

    ``Dict`` (keys sorted):

    | Key | Space | Content |
    |-----|-------|---------|
    | ``imu`` | ``Box(-inf, inf, (6,), float64)`` | gyro (rad/s) then accelerometer (m/s^2), as ``lab/Slotcar-v0`` |
    | ``overhead`` | ``Box(0, 255, (90, 160, 3), uint8)`` | the ``overhead`` camera's RGB frame of the whole track |

    A frame is rendered every control step from the noise-free physics (sensor noise does not
    touch it); ``observation_delay`` delays it by whole frames.

    ## Rewards

    As ``lab/Slotcar-v0``: metres of progress along the slot in the step.

    ## Starting state

    As ``lab/Slotcar-v0``: at rest in the slot at arc position ``U(0, start_spread)`` m.

    ## Episode end

    As ``lab/Slotcar-v0``: termination when the car de-slots; truncation after 5000 steps.

    ## Arguments

    The fields of ``SlotcarConfig``, as for ``lab/Slotcar-v0``:
    ``lab.make("lab/SlotcarSeen-v0", episode_seconds=30)``. The frame size is fixed
    (``constants.OBSERVED_FRAME``); ``MujocoEnv.observing`` makes an env with another camera.

    ## Version history

    * v0: first version.
    """

    task_class = SlotcarSeenTask
